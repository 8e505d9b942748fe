"""Seeds of the episodes a run plays: trial k of a run seeded s is the same episode whoever plays it."""

from __future__ import annotations

import numpy as np


def episode_seed(seed: int, trial: int) -> int:
    """Env seed of trial ``trial`` of a run seeded ``seed`` (independent streams across seeds)."""
    return int(np.random.SeedSequence((seed, trial)).generate_state(1)[0])


EVAL_STREAM = 0xE7A1


def eval_episode_seed(seed: int, k: int) -> int:
    """Env seed of evaluation trial ``k`` (a stream disjoint from :func:`episode_seed`'s)."""
    return int(np.random.SeedSequence((seed, k, EVAL_STREAM)).generate_state(1)[0])
