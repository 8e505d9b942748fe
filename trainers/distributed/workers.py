"""Rollout workers: each hosts one env and a player of the algorithm and plays batches of trials.

``Worker`` is plain Python (the in-process tests use it directly); :func:`remote_worker_class` wraps it
as a Ray actor class (``num_cpus=1``, ``max_restarts``; ``max_task_retries=0`` so the driver *sees* a
death and re-submits the batch itself, see :mod:`trainers.distributed.learner`). What it plays comes
from the algorithm's :class:`trainers.distributed.program.Program` (``program.player``; the modular
algorithm's is a ``RecordingTeam``). A restarted actor re-runs ``__init__`` (fresh env and player, the
program's ``shared`` object fetched again from Ray's object store, where the driver holds it for the
whole run) and needs nothing else: every batch brings the tables it is to be played on.
"""

from __future__ import annotations

import os
import pickle
import time
from typing import Any

from trainers.distributed.program import TrialResult, program_for


class Worker:
    """One env + one player of the algorithm; ``run_batch`` plays consecutive trials on given tables.

    ``shared``: the program's ``setup`` result (the gate's behaviour modules; None for modular); the
    learner passes a reference to it in Ray's object store, which Ray resolves before ``__init__``."""

    def __init__(self, config_data: dict[str, Any], shared: Any = None):
        from trainers.config import validate_config

        self.config = validate_config(config_data)
        program = program_for(self.config)
        self.env = program.make_env(self.config, playing=True)
        self.team = program.player(self.config, self.env, shared)
        self.loaded_version: int | None = None

    def pid(self) -> int:
        return os.getpid()

    def ping(self) -> bool:
        return True

    def run_batch(self, trials: list[int], version: int, tables: dict | bytes) -> dict[str, Any]:
        """Play ``trials`` in order, starting from ``tables`` (master version ``version``, as the
        program publishes it; the learner sends it pickled, by value or through the object store).

        The player learns from its own trials within the batch (as the single-process run does); the
        master applies the returned experience. Returns ``{"results": [TrialResult...], "load_s",
        "load_cpu_s" (this thread's CPU time of the load), "play_s", "pid"}``.
        """
        t0, c0 = time.perf_counter(), time.thread_time()
        if isinstance(tables, bytes):    # a player may unpickle into the memory of its old tables
            tables = getattr(self.team, "loads", pickle.loads)(tables)
        self.team.load(tables)          # always: the local copy has learned from the previous batch
        self.loaded_version = version
        load_s, load_cpu_s = time.perf_counter() - t0, time.thread_time() - c0
        results: list[TrialResult] = [self.team.play(self.env, k) for k in trials]  # each on its own stream
        return {"results": results, "load_s": load_s, "load_cpu_s": load_cpu_s,
                "play_s": time.perf_counter() - t0 - load_s,
                "pid": os.getpid()}

    def close(self) -> None:
        self.env.close()


def remote_worker_class(max_restarts: int):
    """``Worker`` as a Ray actor class (1 CPU each, restarted up to ``max_restarts`` times)."""
    import ray

    return ray.remote(num_cpus=1, max_restarts=max_restarts, max_task_retries=0)(Worker)
