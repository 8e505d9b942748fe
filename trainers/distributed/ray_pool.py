"""The Ray side of a run: starting or joining Ray, the worker actors, and surviving their deaths.

``RayPool`` hands batches to idle worker actors and gives back the batches that completed. A worker
whose process dies is restarted by Ray (``max_restarts``; it gets the algorithm's ``shared`` object
again, which the pool holds for the whole run) and the batch it was playing is queued to run again with
the same version and trials (``retry``); the driver merges each batch once (by batch index), so every
trial is played to completion and logged exactly once. Workers are managed here, not by
``ray.util.ActorPool`` (which drops a restarted actor).
"""

from __future__ import annotations

import os
import pickle
import sys
import time
import uuid
from collections import deque
from pathlib import Path
from typing import Any

from trainers.distributed.options import Options
from trainers.distributed.workers import remote_worker_class
from trainers.errors import ConfigError

INLINE_BYTES = 64 * 1024  # below Ray's 100 KB limit for arguments inlined into a task


def runtime_env() -> dict:
    """Ray runtime env of the workers: ``PYTHONPATH`` leads to this checkout (harmless when installed)."""
    root = str(Path(__file__).resolve().parents[2])
    paths = [root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}}


def init_ray(options: Options) -> bool:
    """Connect to (or start) Ray; returns whether this call started it (and must shut it down)."""
    import ray

    if ray.is_initialized():
        return False
    if options.address:
        ray.init(address=options.address, runtime_env=runtime_env(), log_to_driver=False)
    else:
        cpus = max(os.cpu_count() or 1, options.workers or 0)
        # address="local": always a fresh embedded Ray, never a stray cluster found on this machine.
        ray.init(address="local", num_cpus=cpus, runtime_env=runtime_env(), include_dashboard=False,
                 log_to_driver=False)
    return True


def _actor_errors() -> tuple:
    import ray.exceptions as rex

    return tuple(e for e in (getattr(rex, "RayActorError", None), getattr(rex, "ActorUnavailableError", None),
                             getattr(rex, "ActorDiedError", None)) if e is not None)


class RayPool:
    """``workers`` Ray actors playing batches (``None``: one per CPU of the cluster)."""

    def __init__(self, algorithm, config, shared: Any, options: Options, workers: int | None):
        import ray

        self._ray = ray
        self.options = options
        self.started = init_ray(options)
        self.actors: list = []
        try:
            self.workers = self._size(workers)
            Actor = remote_worker_class(options.max_restarts)
            data = config.model_dump(mode="json")
            tag = uuid.uuid4().hex[:8]  # named actors: `ray list actors` shows them, tests find their pids
            # Each actor (a restarted one again) gets `shared` at construction. Small: by value, inlined in
            # the creation task; large: put once and held here for the whole run, as a restart re-fetches it.
            self._shared = shared if shared is None or len(pickle.dumps(shared)) < INLINE_BYTES else ray.put(shared)
            self.actors = [Actor.options(name=f"mas-worker-{i}-{tag}").remote(algorithm, data, self._shared)
                           for i in range(self.workers)]
        except BaseException:
            self.close()
            raise
        self.failures = [0] * self.workers
        self._suspect = [False] * self.workers
        self._idle = deque(range(self.workers))
        self.retry: deque[int] = deque()       # batches to re-run (their worker died)
        self._inflight: dict = {}               # ObjectRef -> (batch, worker, trials)
        self.restarts = 0
        self._errors = _actor_errors()

    def _size(self, workers: int | None) -> int:
        cpus = int(self._ray.cluster_resources().get("CPU", 1))
        n = max(cpus, 1) if workers is None else workers
        wait_s = float(os.environ.get("MAS_WAIT_FOR_CPUS_S", "300")) if self.options.address else 0.0
        deadline = time.monotonic() + wait_s
        while n > cpus and time.monotonic() < deadline:  # worker nodes may still be joining
            time.sleep(2)
            cpus = int(self._ray.cluster_resources().get("CPU", 1))
        if n > cpus:
            raise ConfigError(f"--workers {n}: the Ray cluster has only {cpus} CPUs")
        return n

    def handle(self, blob: bytes):
        """A published version for the calls: small passed by value (inlined into each task), large put
        once in the object store."""
        return blob if len(blob) < INLINE_BYTES else self._ray.put(blob)

    def alive(self) -> int:
        return self.workers - sum(f > self.options.max_restarts for f in self.failures)

    def idle(self) -> bool:
        return bool(self._idle)

    def submit(self, j: int, trials: list[int], version: int, handle) -> None:
        w = self._idle.popleft()
        method = self.actors[w].run_batch
        if self._suspect[w]:  # just died: let Ray hold the call until the restarted actor is up
            method = method.options(max_task_retries=-1)
        self._inflight[method.remote(trials, version, handle)] = (j, w, trials)

    def busy(self) -> bool:
        return bool(self._inflight)

    def collect(self) -> list[tuple[int, int, dict]]:
        """Wait for a batch; returns the completed ``(batch, worker, output)`` (a failed batch goes to ``retry``)."""
        ready, _ = self._ray.wait(list(self._inflight), num_returns=1)
        done = []
        for ref in ready:
            j, w, trials = self._inflight.pop(ref)
            try:
                out = self._ray.get(ref)
            except self._errors as err:
                self.failures[w] += 1
                self.restarts += 1
                self.retry.append(j)
                print(f"mas train: worker {w} died during trials {trials[0]}..{trials[-1]} ({type(err).__name__}); "
                      "re-running them",
                      file=sys.stderr)
                if self.failures[w] <= self.options.max_restarts:
                    self._suspect[w] = True
                    self._idle.append(w)
                continue
            self._suspect[w] = False
            self._idle.append(w)
            done.append((j, w, out))
        return done

    def close(self) -> None:
        for actor in self.actors:
            try:
                self._ray.kill(actor)
            except Exception:  # noqa: BLE001 - already dead
                pass
        self.actors = []
        if self.started:
            self._ray.shutdown()
            self.started = False
