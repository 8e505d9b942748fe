"""A Ray run's driver in a child process that is started again when Ray takes it down.

Ray's core worker ends the process of a driver whose node died (its object store connection breaks, or
its GCS is gone for a minute): no exception, the process just exits. So ``mas train`` forks before it
starts Ray or imports TensorBoard, and the child runs the driver. A child that ends by itself says how
(over a pipe): done, an error it printed, an interrupt; its exit status is the command's. A child that
dies without a word died with Ray: the parent forks a new one, which resumes the run folder from its
newest checkpoint (a checkpoint holds the schedule's position, so the run ends as an uninterrupted one
would), up to ``attempts`` times. A run on a joined cluster (``--address``) is not started again: the
parent prints the one line that says how to resume it and exits 1.

Where ``os.fork`` does not exist the driver runs in this process, unsupervised.
"""

from __future__ import annotations

import os
import signal
import sys
import traceback
from typing import Callable

DONE = b"done"


def supervised(run: Callable[[int], int], *, attempts: int, run_dir, joined: bool) -> int:
    """``run(attempt)`` in a forked child, forked again after a death without a word; the exit status."""
    if not hasattr(os, "fork"):
        return run(0)
    for attempt in range(attempts + 1):
        sys.stdout.flush()
        sys.stderr.flush()
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:   # the child: run, say how it ended, exit
            os.close(read)
            code = 1
            try:
                code = run(attempt)
            except SystemExit as stop:
                code = stop.code if isinstance(stop.code, int) else 1
            except BaseException:  # noqa: BLE001 - a bug: shown as it is, and not run again
                traceback.print_exc()
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os.write(write, DONE)
                os._exit(code)
        os.close(write)
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # the child gets Ctrl-C and reports it
        try:
            with os.fdopen(read, "rb") as pipe:
                word = pipe.read()
            _, status = os.waitpid(pid, 0)
        finally:
            signal.signal(signal.SIGINT, previous)
        code = os.waitstatus_to_exitcode(status)
        if word == DONE:
            return code
        how = f"signal {-code}" if code < 0 else f"exit status {code}"
        if joined:
            print(f"error: the driver died with its Ray cluster ({how}); the checkpointed trials are kept: continue "
                  f"with `mas train --resume {run_dir}`", file=sys.stderr)
            return 1
        if attempt < attempts:
            print(f"mas train: the driver died with its embedded Ray ({how}); starting again from the newest "
                  f"checkpoint of {run_dir} ({attempt + 1} of {attempts})", file=sys.stderr)
    print(f"error: the driver died with its embedded Ray {attempts + 1} times; continue with "
          f"`mas train --resume {run_dir}`", file=sys.stderr)
    return 1
