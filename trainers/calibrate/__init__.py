"""``mas calibrate GAME --out DIR [--workers N | --address A] [--grid default|tiny]``: the v1 game's free
parameters chosen by the protocol of docs/calibration.md.

1. The coarse grid, swept with Ray Tune (:mod:`trainers.calibrate.sweep`): per point and seed, train and
   evaluate (:func:`trainers.calibrate.fit.measure`), the distance to the fit target.
2. The fine star around the coarse best, the same way; the chosen point is the nearest of both
   (:func:`trainers.calibrate.fit.choose`), written to ``DIR/calibration.json`` before anything else runs.
3. The held-out checks on the chosen point and on v0 (:mod:`trainers.calibrate.heldout`).
4. ``DIR/calibration.md``: every point's distance (mean ± se over seeds), the choice, the checks side by side.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from trainers.calibrate.fit import choose
from trainers.calibrate.protocol import PROTOCOLS, coarse_points, fine_points
from trainers.calibrate.sweep import sweep


def calibrate(game: str, out: str | Path, *, grid: str = "default", workers: int | None = None,
              address: str | None = None) -> dict:
    from trainers.calibrate import heldout
    from trainers.calibrate.report import markdown
    from trainers.errors import ConfigError
    from trainers.reproduce.common import on_ray, write_json

    if game not in PROTOCOLS:
        raise ConfigError(f"calibrate: unknown game {game!r} (one of: {', '.join(PROTOCOLS)})")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    protocol, budget = PROTOCOLS[game], PROTOCOLS[game].budgets[grid]
    t0 = time.time()
    with on_ray(address, cpus=workers):
        rows = [{**r, "stage": "coarse"} for r in sweep(game, "coarse", coarse_points(protocol, grid), grid, out)]
        fine = fine_points(protocol, choose(rows, protocol.target)["point"], grid)
        if fine:
            rows += [{**r, "stage": "fine"} for r in sweep(game, "fine", fine, grid, out)]
        chosen = choose(rows, protocol.target)
        fit_s = time.time() - t0
        result = {"game": protocol.name, "grid": grid, "protocol": "docs/calibration.md", "target": protocol.target,
                  "target_text": protocol.target_text, "tolerance_pp": protocol.tolerance_pp,
                  "budget": budget.__dict__, "rows": rows, "chosen": chosen["point"],
                  "chosen_distance": chosen["distance"], "chosen_distance_se": chosen["distance_se"],
                  "meets": chosen["distance"] <= protocol.tolerance_pp, "fit_s": fit_s}
        write_json(out / "calibration.json", result)   # the choice, on record before any held-out check runs
        print(f"mas calibrate: chose {chosen['point']} (distance {chosen['distance']:.1f} pp) in "
              f"{fit_s / 60:.1f} min; now the held-out checks", file=sys.stderr)
        result["heldout"] = heldout.run(protocol, budget, chosen["point"], out)
    result["wall_s"] = time.time() - t0
    write_json(out / "calibration.json", result)
    (out / "calibration.md").write_text(markdown(result), encoding="utf-8")
    print(f"mas calibrate: {out / 'calibration.md'} ({result['wall_s'] / 60:.1f} min)", file=sys.stderr)
    return result
