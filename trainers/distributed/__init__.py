"""Distributed training on Ray for the tabular algorithms: workers, the learner, checkpoints.

- :mod:`trainers.distributed.program`: what one trial ships (record + per-agent transitions) and how
  the master applies it;
- :mod:`trainers.distributed.workers`: the rollout worker (env + team copy), plain and as a Ray actor;
- :mod:`trainers.distributed.learner`: the schedule (batches, trial-order merge, staleness bound),
  circulation, fault handling, logging; ``run(config, ctx, Options(...))``;
- :mod:`trainers.distributed.checkpoint`: atomic versioned checkpoints and resume;
- :mod:`trainers.distributed.cli`: the ``mas train`` flags ``--workers``, ``--address``, ``--resume`` and the rest.

Ray is imported only inside the Ray code paths (``--workers 0`` never imports it).
"""

from trainers.distributed.learner import Options, run

__all__ = ["Options", "run"]
