"""Where a run's time goes: an optional observer of the driver's loop, for benchmarks.

The driver calls ``probe.span(name)`` around each phase of its serial work (``wait`` for a batch,
``apply`` a batch's experience, ``publish`` a version, ``log`` its trials, ``checkpoint``) and
``probe.event(name, **data)`` when something happens (``started``; ``returned``: a worker's batch came
back, with its ``load_s``, ``load_cpu_s`` and ``play_s``; ``merged_all``: before the final save). The default :class:`Probe` does nothing; :class:`TimingProbe` adds up each
span's wall and CPU time (the driver thread's) and keeps what a benchmark needs to find the steady state.
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager, nullcontext
from typing import Any

_NOTHING = nullcontext()


class Probe:
    """Observes nothing."""

    def span(self, name: str):
        return _NOTHING

    def event(self, name: str, **data: Any) -> None:
        pass


class TimingProbe(Probe):
    """Wall and thread-CPU seconds per span; per worker event counts; when every worker had returned once."""

    def __init__(self):
        self.wall: dict[str, float] = defaultdict(float)
        self.cpu: dict[str, float] = defaultdict(float)
        self.count: dict[str, int] = defaultdict(int)
        self.totals: dict[str, float] = defaultdict(float)   # summed event data (load_s, play_s, ...)
        self.t0 = time.perf_counter()
        self.cpu0 = time.thread_time()
        self.workers = 0
        self._returned: set = set()
        self.steady_from_s: float | None = None      # when every worker had returned a batch (all were up)
        self.steady_from_trial = 0                   # trials merged by then
        self.driver_cpu_s = 0.0                      # the loop's CPU time, from started to merged_all

    @contextmanager
    def span(self, name: str):
        t, c = time.perf_counter(), time.thread_time()
        try:
            yield
        finally:
            self.wall[name] += time.perf_counter() - t
            self.cpu[name] += time.thread_time() - c
            self.count[name] += 1

    def event(self, name: str, **data: Any) -> None:
        self.count[name] += 1
        if name == "started":
            self.workers = data["workers"]
            self.t0, self.cpu0 = time.perf_counter(), time.thread_time()
        elif name == "returned":
            for key in ("load_s", "load_cpu_s", "play_s"):
                self.totals[key] += data.get(key, 0.0)
            self._returned.add(data["worker"])
            if self.steady_from_s is None and len(self._returned) >= self.workers:
                self.steady_from_s = time.perf_counter() - self.t0
                self.steady_from_trial = data["merged_trials"]
        elif name == "merged_all":   # the loop's own CPU time: all but waiting and checkpoints
            self.driver_cpu_s = time.thread_time() - self.cpu0 - self.cpu["wait"] - self.cpu["checkpoint"]
