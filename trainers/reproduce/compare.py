"""``mas compare RUN_DIR... --out DIR``: several runs' success curves on the same axes, and a table.

Runs of the same config but for the seed are one group (its label: the config's ``experiment``, or
``experiment (game)`` where groups share one). Per group:

- the training curve: success over the last ``window`` trials (80 % greedy for the gates), mean over
  the group's seeds (min-max band in the PNG), and the first trial from ``window`` on where it reaches
  20 % and 30 % (``None``: not reached), of the mean and of each seed;
- the final greedy success: ``mas eval`` of each run (the algorithm's ``evaluate``, epsilon 0,
  ``eval_trials`` trials), mean ± standard error over seeds and a 95 % t interval;
- wall time (from ``config.yaml`` written to ``tables.mas`` written: the whole run) and decisions per
  second (the records' ``steps`` over that time).

Writes ``compare.png``, ``compare.md`` and ``compare.json`` into ``DIR``; evaluations are cached in
``DIR/evals/`` (keyed by the run folder, its ``tables.mas`` and the trial count), so a second compare
of the same runs evaluates nothing again.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from trainers.errors import ConfigError
from trainers.reproduce.common import rate_curve, records, run_parallel, write_json

LEVELS = (0.2, 0.3)


def trials_to(curve, level: float, window: int = 1) -> int | None:
    """Trials (1-based count) until ``curve`` first reaches ``level`` with a full ``window`` behind it (a
    success among a run's first few trials is no rate); None if it never does."""
    hit = np.flatnonzero(np.asarray(curve)[window - 1:] >= level)
    return int(hit[0]) + window if hit.size else None


def interval(values: list[float]) -> dict:
    """Mean, standard error and 95 % t interval over seeds (se 0 and the mean as interval for one seed)."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    mean = float(x.mean())
    se = float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else 0.0
    half = float(stats.t.ppf(0.975, len(x) - 1) * se) if len(x) > 1 else 0.0
    return {"mean": mean, "se": se, "ci95": [mean - half, mean + half], "per_seed": [float(v) for v in x]}


def _load(run_dir: Path):
    from trainers.config import load_config

    if not (run_dir / "config.yaml").is_file():
        raise ConfigError(f"{run_dir}: not a run folder (no config.yaml)")
    if not (run_dir / "tables.mas").is_file():
        raise ConfigError(f"{run_dir}: not a finished run (no tables.mas)")
    return load_config(run_dir / "config.yaml")


def _evaluate(run_dir: str, trials: int, cache: str) -> dict:
    """Greedy ``mas eval`` of one run, cached in ``cache`` (a worker-process entry point)."""
    from trainers.evaluate import evaluate_run

    tables = Path(run_dir, "tables.mas")
    key = hashlib.sha256(f"{Path(run_dir).resolve()}|{tables.stat().st_mtime_ns}|{trials}".encode()).hexdigest()[:16]
    path = Path(cache) / f"{Path(run_dir).name}-{key}.json"
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    r = evaluate_run(run_dir, trials=trials, epsilon=0.0)
    out = {k: r[k] for k in ("success", "failure", "draw", "trials")}
    write_json(path, out)
    return out


def _timing(run_dir: Path, recs: list[dict]) -> dict:
    wall = (run_dir / "tables.mas").stat().st_mtime - (run_dir / "config.yaml").stat().st_mtime
    steps = sum(int(r.get("steps", 0)) for r in recs)
    return {"wall_s": wall, "decisions": steps, "decisions_per_s": steps / wall if wall > 0 else None}


def compare(run_dirs: list[str | Path], out: str | Path, *, eval_trials: int = 500, window: int = 100,
            workers: int | None = None, title: str = "success rate") -> dict:
    """Compare ``run_dirs`` into ``out`` (module docstring); returns what ``compare.json`` holds."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    dirs = [Path(d) for d in run_dirs]
    if not dirs:
        raise ConfigError("compare: give at least one RUN_DIR")
    configs = [_load(d) for d in dirs]
    (out / "evals").mkdir(parents=True, exist_ok=True)
    evals = run_parallel(_evaluate, [(str(d), eval_trials, str(out / "evals")) for d in dirs], workers)
    groups: dict[str, dict[str, Any]] = {}
    for d, config, ev in zip(dirs, configs, evals):
        data = config.model_dump(mode="json")
        data.pop("seed")
        key = json.dumps(data, sort_keys=True)
        g = groups.setdefault(key, {"experiment": config.experiment, "algo": config.algo.name,
                                    "game": config.game.name, "trials": config.trials, "runs": []})
        recs = records(d)
        g["runs"].append({"run_dir": str(d), "seed": config.seed, "eval": ev, **_timing(d, recs),
                          "curve": rate_curve([r["outcome"] for r in recs], window)})
    names = [g["experiment"] for g in groups.values()]
    result = {"window": window, "eval_trials": eval_trials, "groups": []}
    for g in groups.values():
        label = g["experiment"] if names.count(g["experiment"]) == 1 else f"{g['experiment']} ({g['game']}, {g['trials']})"
        n = min(len(r["curve"]) for r in g["runs"])
        mean = np.mean([r["curve"][:n] for r in g["runs"]], axis=0)
        result["groups"].append({
            "label": label, "algo": g["algo"], "game": g["game"], "trials": g["trials"],
            "seeds": [r["seed"] for r in g["runs"]], "run_dirs": [r["run_dir"] for r in g["runs"]],
            "trials_to": {f"{int(100 * lv)}%": {"mean_curve": trials_to(mean, lv, window),
                                                "per_seed": [trials_to(r["curve"], lv, window) for r in g["runs"]]}
                          for lv in LEVELS},
            "final_train_success": float(mean[-1]) if n else None,
            "greedy_success": interval([r["eval"]["success"] for r in g["runs"]]),
            "wall_s": interval([r["wall_s"] for r in g["runs"]]),
            "decisions_per_s": interval([r["decisions_per_s"] or 0.0 for r in g["runs"]]),
            "curve_mean": [float(v) for v in mean], "curves": [r["curve"] for r in g["runs"]]})
    write_json(out / "compare.json", result)
    plot(result, out / "compare.png", title)
    (out / "compare.md").write_text(markdown(result), encoding="utf-8")
    return result


def plot(result: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for g in result["groups"]:
        n = len(g["curve_mean"])
        y = np.array([c[:n] for c in g["curves"]])
        x = np.arange(1, n + 1)
        line, = ax.plot(x, g["curve_mean"], label=f"{g['label']} ({len(g['seeds'])} seeds)")
        if len(y) > 1:
            ax.fill_between(x, y.min(0), y.max(0), color=line.get_color(), alpha=0.15)
    for lv in LEVELS:
        ax.axhline(lv, color="gray", lw=0.7, ls=":")
    ax.set(title=title, xlabel="trial", ylabel=f"success (last {result['window']} trials)", ylim=(0, 1))
    if max((len(g["curve_mean"]) for g in result["groups"]), default=0) > 20 * min(
            (len(g["curve_mean"]) for g in result["groups"]), default=1):
        ax.set_xscale("log")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(result: dict) -> str:
    pct = lambda v: f"{100 * v:.1f} %"  # noqa: E731
    reach = lambda t: "not reached" if t is None else str(t)  # noqa: E731
    rows = ["| run group | seeds | trials | to 20 % | to 30 % | greedy success (mean ± se) | 95 % interval "
            "| wall s | decisions/s |", "|---|---|---|---|---|---|---|---|---|"]
    for g in result["groups"]:
        gs = g["greedy_success"]
        rows.append(f"| {g['label']} | {len(g['seeds'])} | {g['trials']} | {reach(g['trials_to']['20%']['mean_curve'])} "
                    f"| {reach(g['trials_to']['30%']['mean_curve'])} | {pct(gs['mean'])} ± {pct(gs['se'])} "
                    f"| {pct(gs['ci95'][0])} – {pct(gs['ci95'][1])} | {g['wall_s']['mean']:.0f} "
                    f"| {g['decisions_per_s']['mean']:.1f} |")
    return (f"Training curve: success over the last {result['window']} trials (as played while learning, mean "
            f"over seeds); greedy: `mas eval`, epsilon 0, {result['eval_trials']} trials per run.\n\n"
            + "\n".join(rows) + "\n")
