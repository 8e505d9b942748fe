"""A grid of points swept with Ray Tune: one trial per point (its seeds inside), one CPU each.

``tune.grid_search`` over the points; the experiment lives in ``DIR/tune/<stage>-<hash>`` and a later call
with the same points, seeds and budget restores it (``Tuner.restore``, errored trials resumed), while
each (point, seed) measurement is reused from its own ``fit.json``. Trials report only the fit rates.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from trainers.calibrate.fit import aggregate, measure
from trainers.calibrate.protocol import PROTOCOLS, Point
from trainers.errors import RunError


def _trial(config: dict, game: str, grid_name: str, root: str) -> None:
    from ray import tune

    protocol = PROTOCOLS[game]
    budget = protocol.budgets[grid_name]
    per_seed = [measure(protocol, config["point"], seed, budget, root) for seed in range(budget.seeds)]
    row = aggregate(config["point"], per_seed, protocol.target)
    tune.report({"distance": row["distance"], "per_seed": per_seed})


def sweep(game: str, stage: str, points: list[Point], grid_name: str, root: Path) -> list[dict]:
    """Measure every point (Ray must be running); rows in the points' order, as :func:`aggregate` makes."""
    from ray import tune

    protocol = PROTOCOLS[game]
    budget = protocol.budgets[grid_name]
    root = root.resolve()
    spec = json.dumps({"points": points, "budget": budget.__dict__, "config": protocol.config}, sort_keys=True,
                      default=str)
    name = f"{stage}-{hashlib.sha1(spec.encode()).hexdigest()[:8]}"
    storage = root / "tune"
    trainable = tune.with_resources(tune.with_parameters(_trial, game=game, grid_name=grid_name, root=str(root)),
                                    {"cpu": 1})
    path = storage / name
    if tune.Tuner.can_restore(str(path)):
        tuner = tune.Tuner.restore(str(path), trainable=trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(trainable, param_space={"point": tune.grid_search(points)},
                           run_config=tune.RunConfig(name=name, storage_path=str(storage), verbose=1))
    results = tuner.fit()
    errors = [r.error for r in results if r.error is not None]
    if errors:
        raise RunError(f"mas calibrate: {len(errors)} of {len(points)} {stage} trial(s) failed; the first: "
                       f"{str(errors[0]).strip().splitlines()[-1]} (run again to resume)")
    by_point = {json.dumps(r.config["point"], sort_keys=True): r.metrics["per_seed"] for r in results}
    return [aggregate(p, by_point[json.dumps(p, sort_keys=True)], protocol.target) for p in points]
