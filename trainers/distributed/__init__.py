"""The runner of every algorithm, in process or on Ray: the run loop, workers, checkpoints.

- :mod:`.driver`: the one run loop (schedule, trial-order merge, logging, checkpoints, resume);
  ``train(algorithm, config, ctx, Options(...))``;
- :mod:`.options`: placement and schedule (workers, batch, staleness bound);
- :mod:`.workers`: the rollout worker (env + the algorithm's player), plain and as a Ray actor;
- :mod:`.ray_pool`: Ray's side (start or join, actors, restarts of dead workers);
- :mod:`.checkpoint`: atomic versioned checkpoints; :mod:`.probe`: timing hooks for benchmarks;
- :mod:`.cli`: the ``mas train`` flags ``--workers``, ``--address``, ``--resume`` and the rest.

It knows no algorithm (an import-linter contract checks it): it is handed one. Ray is imported only
when a run uses it (``--workers 0`` never imports it).
"""

from trainers.distributed.driver import train
from trainers.distributed.options import Options

__all__ = ["Options", "train"]
