"""``calibration.md``: every grid point's fit distance, the chosen point, the held-out checks on v0 and v1."""

from __future__ import annotations

from trainers.calibrate.fit import label


def _pm(mean: float, se: float | None, scale: float = 100.0) -> str:
    return f"{scale * mean:.1f}" + ("" if se is None else f" ± {scale * se:.1f}")


def markdown(result: dict) -> str:
    keys = list(result["target"])
    rows = sorted(result["rows"], key=lambda r: r["distance"])
    b = result["budget"]
    lines = [f"# Calibration of `{result['game']}` ({result['grid']} grid)", "",
             f"Protocol: [docs/calibration.md](../../calibration.md). Fit target: {result['target_text']}. "
             f"{b['seeds']} seeds per point, {b['trials']} training trials, {b['eval_trials']} evaluation trials "
             f"per mode. Distance: RMS over the target's rates, percentage points (mean ± se over seeds). "
             f"Fit in {result['fit_s'] / 60:.1f} min, all in {result.get('wall_s', result['fit_s']) / 60:.1f} min.", "",
             f"**Chosen:** {label(result['chosen'])}: distance {_pm(result['chosen_distance'], result['chosen_distance_se'], 1)} "
             f"pp, which {'meets' if result['meets'] else 'does not meet'} the tolerance of "
             f"{result['tolerance_pp']:g} pp.", "",
             "## Every point, nearest first", "",
             "| stage | point | distance (pp) | " + " | ".join(keys) + " |",
             "|---|---|---|" + "---|" * len(keys),
             "| target | | 0 | " + " | ".join(f"{100 * result['target'][k]:.1f}" for k in keys) + " |"]
    for r in rows:
        lines.append(f"| {r['stage']} | {label(r['point'])} | {_pm(r['distance'], r['distance_se'], 1)} | "
                     + " | ".join(_pm(r["rates"][k]["mean"], r["rates"][k]["se"]) for k in keys) + " |")
    held = result.get("heldout")
    if held:
        lines += ["", "## Held-out checks (never read by the chooser), v0 beside v1 at the chosen point", "",
                  "| claim | paper | v0 | v1 |", "|---|---|---|---|"]
        v0 = {c["id"]: c for c in held["v0"]["claims"]}
        for c in held["v1"]["claims"]:
            mark = "" if c["heldout"] else " (neighbour of the fit target, not held out)"
            old = v0.get(c["id"])
            lines.append(f"| {c['text']}{mark} | {c['paper']} | "
                         + (f"{old['held']}: {old['ours']}" if old else "–") + f" | {c['held']}: {c['ours']} |")
        lines += ["", "Each measured alone:", ""]
        for version in ("v0", "v1"):
            lines += [f"- `{cmd}`" for cmd in held[version]["commands"].values()]
    return "\n".join(lines) + "\n"
