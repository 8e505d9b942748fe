"""Rollout workers: each hosts one env and a copy of the team's learners and plays batches of trials.

``Worker`` is plain Python (the in-process tests use it directly); :func:`remote_worker_class` wraps it
as a Ray actor class (``num_cpus=1``, ``max_restarts``; ``max_task_retries=0`` so the driver *sees* a
death and re-submits the batch itself, see :mod:`trainers.distributed.learner`). A restarted actor
re-runs ``__init__`` (fresh env and team) and needs nothing else: every batch brings the tables it is
to be played on.
"""

from __future__ import annotations

import os
import time
from typing import Any

from trainers.distributed.program import RecordingTeam, TrialResult, trial_rng


class Worker:
    """One env + one ``RecordingTeam``; ``run_batch`` plays consecutive trials on given tables."""

    def __init__(self, config_data: dict[str, Any]):
        from trainers.config import validate_config
        from trainers.games import make_env

        self.config = validate_config(config_data)
        self.env = make_env(self.config.game)
        self.team = RecordingTeam(self.env, self.config)
        self.loaded_version: int | None = None

    def pid(self) -> int:
        return os.getpid()

    def ping(self) -> bool:
        return True

    def run_batch(self, trials: list[int], version: int, tables: dict) -> dict[str, Any]:
        """Play ``trials`` in order, starting from ``tables`` (master version ``version``).

        The team learns from its own trials within the batch (as the single-process run does); the
        master applies the returned experience. Returns ``{"results": [TrialResult...], "load_s",
        "play_s", "pid"}``.
        """
        t0 = time.perf_counter()
        self.team.load(tables)          # always: the local copy has learned from the previous batch
        self.loaded_version = version
        load_s = time.perf_counter() - t0
        results: list[TrialResult] = [self.team.play(self.env, k, trial_rng(self.config.seed, k)) for k in trials]
        return {"results": results, "load_s": load_s, "play_s": time.perf_counter() - t0 - load_s,
                "pid": os.getpid()}

    def close(self) -> None:
        self.env.close()


def remote_worker_class(max_restarts: int):
    """``Worker`` as a Ray actor class (1 CPU each, restarted up to ``max_restarts`` times)."""
    import ray

    return ray.remote(num_cpus=1, max_restarts=max_restarts, max_task_retries=0)(Worker)
