"""Rollout workers: each hosts one env and a player of the algorithm and plays batches of trials.

``Worker`` is plain Python (the in-process run of an algorithm without a ``local`` player uses it
directly); :func:`remote_worker_class` makes :class:`RemoteWorker` a Ray actor class (``num_cpus=1``,
``max_restarts``; ``max_task_retries=0`` so the driver *sees* a death and re-submits the batch itself). A
restarted actor re-runs ``__init__`` (fresh env and player, the algorithm's ``shared`` object fetched
again from Ray's object store, where the driver holds it for the whole run) and needs nothing else:
every batch brings the master version it is to be played on.

``RemoteWorker`` gets the algorithm and ``shared`` pickled and builds its ``Worker`` inside a ``try``:
a construction that fails (an algorithm module the worker cannot import, a config it rejects) is kept
and reported by ``ready()`` as data, instead of an actor that Ray restarts into the same failure.
"""

from __future__ import annotations

import os
import pickle
import time
import traceback
from typing import Any, Optional

from trainers.algorithm import Algorithm, TrialResult
from trainers.errors import ConfigError


class Worker:
    """One env + one player of ``algorithm``; ``run_batch`` plays consecutive trials on a given version.

    ``config``: the run's config as ``model_dump(mode="json")`` (a worker validates it with the
    algorithm's own schema); ``shared``: the algorithm's ``setup`` result."""

    def __init__(self, algorithm: Algorithm, config_data: dict[str, Any], shared: Any = None):
        self.config = algorithm.parse_config(config_data)
        self.env = algorithm.make_env(self.config, playing=True)
        self.player = algorithm.player(self.config, self.env, shared)

    def pid(self) -> int:
        return os.getpid()

    def run_batch(self, trials: list[int], version: int, published: bytes) -> dict[str, Any]:
        """Play ``trials`` in order, starting from master version ``version`` (``published``: the
        algorithm's ``publish`` of it, pickled; a player may unpickle it its own way, ``loads``).

        Returns ``{"results": [TrialResult...], "load_s", "load_cpu_s", "play_s", "pid"}`` (the load's
        wall and thread-CPU seconds, for ``perf/`` figures)."""
        t0, c0 = time.perf_counter(), time.thread_time()
        self.player.load(getattr(self.player, "loads", pickle.loads)(published))  # always: it learned since
        load_s, load_cpu_s = time.perf_counter() - t0, time.thread_time() - c0
        results: list[TrialResult] = [self.player.play(self.env, k) for k in trials]
        return {"results": results, "load_s": load_s, "load_cpu_s": load_cpu_s,
                "play_s": time.perf_counter() - t0 - load_s, "pid": os.getpid()}

    def close(self) -> None:
        self.env.close()


def setup_failure(err: BaseException) -> dict[str, Any]:
    """What a driver needs of a worker's failed construction: the error's type and message, whether it
    is the user's (a config the algorithm rejects, a module that cannot be imported), where it was raised."""
    frames = traceback.extract_tb(err.__traceback__)
    where = f"{frames[-1].filename}:{frames[-1].lineno}" if frames else ""
    return {"type": type(err).__name__, "message": str(err), "user": isinstance(err, (ConfigError, ImportError)),
            "where": where}


def pack(obj: Any) -> bytes:
    """``obj`` pickled for a :class:`RemoteWorker` (cloudpickle, as Ray pickles arguments)."""
    from ray import cloudpickle

    return cloudpickle.dumps(obj)


class RemoteWorker:
    """The Ray actor: a ``Worker`` built from the pickled algorithm and ``shared``; ``ready()`` is None or
    the :func:`setup_failure` of its construction."""

    def __init__(self, algorithm_blob: bytes, config_data: dict[str, Any], shared_blob: Optional[bytes]):
        self.worker: Optional[Worker] = None
        self.failure: Optional[dict[str, Any]] = None
        try:
            from ray import cloudpickle

            algorithm = cloudpickle.loads(algorithm_blob)
            shared = None if shared_blob is None else cloudpickle.loads(shared_blob)
            self.worker = Worker(algorithm, config_data, shared)
        except Exception as err:  # noqa: BLE001 - reported to the driver by ready()
            self.failure = setup_failure(err)

    def ready(self) -> Optional[dict[str, Any]]:
        return self.failure

    def pid(self) -> int:
        return os.getpid()

    def run_batch(self, trials: list[int], version: int, published: bytes) -> dict[str, Any]:
        if self.worker is None:
            raise RuntimeError(f"worker not constructed: {self.failure['type']}: {self.failure['message']}")
        return self.worker.run_batch(trials, version, published)


def remote_worker_class(max_restarts: int):
    """:class:`RemoteWorker` as a Ray actor class (1 CPU each, restarted up to ``max_restarts`` times)."""
    import ray

    return ray.remote(num_cpus=1, max_restarts=max_restarts, max_task_retries=0)(RemoteWorker)
