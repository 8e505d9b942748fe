"""The fit: one point's measurement, its distance to the fit target, and the choice among points.

This module and :mod:`trainers.calibrate.sweep` are what chooses; an import-linter contract forbids them
the held-out code and the paper's claims, so nothing a held-out check measures can reach the choice.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

from trainers.calibrate.protocol import Budget, Point, Protocol, option_sets


def point_id(point: Point) -> str:
    """A stable folder name of a point: a short hash of its sorted options."""
    return hashlib.sha1(json.dumps(point, sort_keys=True).encode()).hexdigest()[:10]


def label(point: Point) -> str:
    return ", ".join(f"{k}={'anywhere' if v is None else v}" for k, v in point.items())


def overrides(protocol: Protocol, point: Point, extra: tuple[str, ...] = ()) -> list[str]:
    """``--set`` overrides that play ``protocol``'s v1 game at ``point``."""
    return [f"game.name={protocol.name}", "logging.tensorboard=false", *extra,
            *option_sets(protocol, point)]


def measure(protocol: Protocol, point: Point, seed: int, budget: Budget, root: str) -> dict[str, float]:
    """Train the protocol's config at ``point`` for seed ``seed`` and evaluate it; the fit rates (reused
    from ``root/points/<id>/seed<k>/fit.json`` when that exists for this very measurement)."""
    from trainers.evaluate import evaluate_run
    from trainers.reproduce.common import train_one, write_json

    sets = [*overrides(protocol, point, budget.extra), f"trials={budget.trials}"]
    if protocol.game == "offense5on4":   # the behaviour modules, pretrained once per point
        sets.append(f"algo.pretrain.cache={Path(root).resolve() / 'cache'}")
    folder = Path(root).resolve() / "points" / point_id(point) / f"seed{seed}"
    key = {"point": point, "seed": seed, "overrides": sets, "eval_trials": budget.eval_trials,
           "evaluations": protocol.evaluations}
    done = folder / "fit.json"
    if done.is_file():
        saved = json.loads(done.read_text(encoding="utf-8"))
        if saved.get("key") == key:
            return saved["rates"]
    run_dir = train_one(protocol.config, sets, seed, str(folder / "run"))
    rates = {}
    for mode, epsilon in protocol.evaluations.items():
        r = evaluate_run(run_dir, trials=budget.eval_trials, epsilon=epsilon)
        for outcome in ("success", "failure", "draw"):
            rates[f"{mode}_{outcome}" if mode else outcome] = float(r[outcome])
    write_json(done, {"key": key, "rates": rates})
    return rates


def distance(rates: dict[str, float], target: dict[str, float]) -> float:
    """Root mean square of (rate - target) over the target's rates, in percentage points."""
    return 100 * math.sqrt(sum((rates[k] - v) ** 2 for k, v in target.items()) / len(target))


def _mean_se(xs: list[float]) -> tuple[float, float | None]:
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, None
    return m, math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1) / len(xs))


def aggregate(point: Point, per_seed: list[dict[str, float]], target: dict[str, float]) -> dict:
    """A point's row: per-seed rates and distances, each rate and the distance as mean ± se."""
    dists = [distance(r, target) for r in per_seed]
    d, se = _mean_se(dists)
    rates = {k: dict(zip(("mean", "se"), _mean_se([r[k] for r in per_seed]))) for k in per_seed[0]}
    return {"point": point, "id": point_id(point), "distance": d, "distance_se": se, "distances": dists,
            "rates": rates, "per_seed": per_seed}


def choose(rows: list[dict], target: dict[str, float]) -> dict:
    """The row of smallest mean distance to ``target`` (the first such in ``rows``' order). It reads each
    row's fit rates only, and recomputes the distance from them."""
    def score(row: dict) -> float:
        return sum(distance(r, target) for r in row["per_seed"]) / len(row["per_seed"])

    return min(rows, key=score)
