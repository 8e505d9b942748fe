"""A plug-in algorithm whose players cannot be made (a bug of its own, not the user's config), for
tests/test_distributed_faults.py; a module of its own so that Ray workers import it as the driver does."""

from __future__ import annotations

from typing import Literal

from trainers.algorithms.random_policy import RandomAlgoConfig, RandomAlgorithm


class BrokenConfig(RandomAlgoConfig):
    name: Literal["broken_player"] = "broken_player"


class Broken(RandomAlgorithm):
    name = "broken_player"
    config = BrokenConfig

    def player(self, config, env, shared):
        raise RuntimeError("no player today")
