"""Distributed training on Ray for the tabular algorithms (``modular``, ``gate``): workers, the learner,
checkpoints.

- :mod:`trainers.distributed.program`: the per-algorithm seam (``Program``: the master, what a worker
  plays and ships per trial, how the master applies it, per-trial logging, ``tables.mas``), registered
  with each algorithm, and the modular algorithm's program (record + per-agent transitions); the gate's
  is ``trainers.experiments.gate.GATE``;
- :mod:`trainers.distributed.workers`: the rollout worker (env + the algorithm's player), plain and as a
  Ray actor;
- :mod:`trainers.distributed.learner`: the schedule (batches, trial-order merge, staleness bound),
  circulation, fault handling, logging; ``run(config, ctx, Options(...))``;
- :mod:`trainers.distributed.checkpoint`: atomic versioned checkpoints and resume;
- :mod:`trainers.distributed.cli`: the ``mas train`` flags ``--workers``, ``--address``, ``--resume`` and the rest.

Ray is imported only inside the Ray code paths (``--workers 0`` never imports it).
"""

from trainers.distributed.learner import Options, run

__all__ = ["Options", "run"]
