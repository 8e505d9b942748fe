"""How a run is placed and scheduled: workers, batch, staleness bound, checkpoints, restarts.

Schedule (deterministic, independent of timing and of how many workers there are): trials
``start..total-1`` are cut into batches of ``batch`` consecutive trials, one remote call each. ``M_v`` is
the master after merging batches ``0..v-1``; batch ``j`` is played on ``M_{max(0, j - lag)}``. A trial's
*staleness* is how many earlier trials its tables lack: with a player that learns while it plays, at most
``lag * batch`` (the batch's own earlier trials it learned itself), without, up to ``lag * batch + batch
- 1``. So ``lag`` is the largest that keeps the staleness within ``max_staleness``.

Defaults (:meth:`Options.schedule`), staleness first, since stale tables slow a learner whose successes
feed back into its policy: in process, batch 1 and staleness 0; from 3 workers on, batch 1 and the least
staleness that keeps every worker busy; on 1 or 2 workers batch 8 (a batch's trials amortize the load of
a master version), at the least staleness that keeps them busy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from trainers.errors import ConfigError

DEFAULT_BATCH = 8       # trials per remote call on 1-2 workers, and the most a derived batch takes
CHECKPOINT_TRIALS = 100  # default trials between checkpoints, per worker


@dataclass
class Options:
    """``mas train --workers/--address/--batch/--max-staleness/--checkpoint-every/--max-restarts/--dashboard``."""

    workers: Optional[int] = None        # 0: in the driver, no Ray; None: the algorithm's default
    address: Optional[str] = None        # None: embedded local Ray; "auto" | "HOST:PORT": join a cluster
    batch: Optional[int] = None          # trials per remote call; None: see schedule()
    max_staleness: Optional[int] = None  # trials; None: see schedule()
    # trials between checkpoints (0: none but the final one); None: CHECKPOINT_TRIALS per worker, so that
    # checkpoints come as often in time and cost the driver the same share of its work on any number of
    # workers (a checkpoint does not change the run)
    checkpoint_every: Optional[int] = None
    keep: int = 2                        # checkpoints kept
    max_restarts: int = 3                # restarts per worker (and of the embedded Ray) before the run stops
    dashboard: bool = False              # the embedded Ray with its dashboard (needs ray[default])

    def __post_init__(self):
        if self.workers is not None and self.workers < 0:
            raise ConfigError(f"--workers: must be >= 0, got {self.workers}")
        if self.batch is not None and self.batch < 1:
            raise ConfigError(f"--batch: must be >= 1, got {self.batch}")
        if self.max_staleness is not None and self.max_staleness < 0:
            raise ConfigError(f"--max-staleness: must be >= 0, got {self.max_staleness}")
        if (self.checkpoint_every is not None and self.checkpoint_every < 0) or self.keep < 1 or self.max_restarts < 0:
            raise ConfigError("--checkpoint-every >= 0, keep >= 1, max_restarts >= 0 needed")

    def schedule(self, workers: int, learns_while_playing: bool = True) -> tuple[int, int]:
        """``(batch, max_staleness)`` on ``workers`` workers (0: in process), the defaults filled in."""
        own = 0 if learns_while_playing else 1    # a batch's own earlier trials count, or not
        busy = max(workers - 1, 0)  # batches beyond the oldest unmerged one that keep every worker busy
        if self.batch is not None:
            batch = self.batch
            staleness = busy * batch + own * (batch - 1) if self.max_staleness is None else self.max_staleness
        elif self.max_staleness is not None:
            staleness = self.max_staleness
            if workers == 0:
                batch = 1
            elif busy == 0:
                batch = min(DEFAULT_BATCH, staleness + 1) if own else DEFAULT_BATCH
            else:   # the largest batch up to the default whose lag keeps every worker busy
                batch = min(DEFAULT_BATCH, max(1, (staleness + own) // (busy + own)))
        elif workers == 0:
            return 1, 0
        elif busy <= 1:
            batch = DEFAULT_BATCH
            staleness = busy * batch + own * (batch - 1)
        else:
            batch, staleness = 1, busy
        if own and staleness < batch - 1:
            raise ConfigError(f"--max-staleness {staleness}: this algorithm's players act on the version they "
                              f"are given, so a batch of {batch} lacks up to {batch - 1} trials; give "
                              f"--batch {staleness + 1} or less")
        return batch, staleness

    def lag(self, workers: int, learns_while_playing: bool = True) -> int:
        batch, staleness = self.schedule(workers, learns_while_playing)
        own = 0 if learns_while_playing else batch - 1
        return (staleness - own) // batch

    def checkpoint_interval(self, workers: int) -> int:
        """Trials between checkpoints on ``workers`` workers (0: only the final one)."""
        return CHECKPOINT_TRIALS * max(workers, 1) if self.checkpoint_every is None else self.checkpoint_every
