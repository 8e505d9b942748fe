"""Figs. 13 and 15 of the paper: the 5-on-4 gate's learning curves and its greedy / random evaluation.

``fig13``: ``configs/offense5on4.yaml`` (with the receivers' estimators) for seeds 0..K-1;
``fig15``: the same plus ``configs/offense5on4_no_estimators.yaml`` (the comparison the figure makes).
The behaviour modules are pretrained once (cached, see :mod:`trainers.algorithms.gate.behaviours`) before the
runs start. Every run is then evaluated ``--eval-trials`` times 100 % greedy (``epsilon 0``) and 100 %
random (``epsilon 1``), as ``mas eval`` does. Writes into ``DIR``:

``results.json``::

    {"figure": "fig13", "window": 100, "trials": 5000,
     "configs": {"estimators": {"config": ..., "seeds": [0, 1, 2],
                                "success_rate" / "failure_rate" / "draw_rate": [[per trial] per seed],
                                "passes": [[per trial] per seed],
                                "summary": {"success_at_900", "success_at_1000", "converged_success"
                                            (mean of the last 300 trials), "passes_first_half",
                                            "passes_second_half", each mean over seeds, "per_seed": {...}},
                                "eval": {"greedy": {"success", "failure", "draw", "per_seed": [...]},
                                         "random": {...}}},
                 "no_estimators": {...}},
     "checks": {...each target from the paper's numbers, true/false, with the numbers}}

``<fig>_rates.png`` (success / failure / draw over the last 100 trials vs trial, mean over seeds and
min-max band; Fig. 13a / Fig. 15), ``<fig>_passes.png`` (passes per episode, 100-trial moving mean;
Fig. 13b) and ``<fig>.md`` (our numbers beside the paper's).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trainers.reproduce.common import CONFIGS, rate_curve, records, resolve, run_parallel, train_one, write_json

WINDOW = 100
CONFIG_FILES = {"estimators": CONFIGS / "offense5on4.yaml", "no_estimators": CONFIGS / "offense5on4_no_estimators.yaml"}
LABELS = {"estimators": "with receivers' estimators (512 states)", "no_estimators": "without estimators (32 states)"}
PAPER = {"estimators": {"success_at_900": 0.30, "greedy": (0.55, 0.35, 0.10), "random": (0.02, 0.97, 0.01)},
         "no_estimators": {"converged_success": 0.21}}


def _evaluate(run_dir: str, trials: int, epsilon: float) -> dict:
    from trainers.evaluate import evaluate_run

    r = evaluate_run(run_dir, trials=trials, epsilon=epsilon)
    return {k: r[k] for k in ("success", "failure", "draw", "trials")}


def _moving(x: list[float], window: int) -> list[float]:
    c = np.cumsum([0.0, *x])
    return [float((c[k + 1] - c[max(0, k + 1 - window)]) / (k + 1 - max(0, k + 1 - window))) for k in range(len(x))]


def summarize(recs_per_seed: list[list[dict]]) -> dict:
    per_seed = []
    for recs in recs_per_seed:
        outs = [r["outcome"] for r in recs]
        s = np.array([o == "success" for o in outs], dtype=float)
        passes = np.array([r["passes"] for r in recs], dtype=float)
        n = len(recs)
        at = lambda t: float(s[max(0, t - WINDOW):t].mean()) if n >= t else float("nan")  # noqa: E731
        per_seed.append({"success_at_900": at(900), "success_at_1000": at(1000),
                         "converged_success": float(s[-min(300, n):].mean()),
                         "last100": {o: float(np.mean([x == o for x in outs[-WINDOW:]]))
                                     for o in ("success", "failure", "draw")},
                         "passes_first_half": float(passes[:n // 2].mean()),
                         "passes_second_half": float(passes[n // 2:].mean())})
    keys = [k for k in per_seed[0] if k != "last100"]
    out = {k: float(np.mean([p[k] for p in per_seed])) for k in keys}
    out["per_seed"] = per_seed
    return out


def plan(out: Path, *, seeds: int, overrides: list[str], figure: str = "fig13") -> list[tuple]:
    """The training runs of the figure: ``train_one`` jobs (config, overrides, seed, run folder)."""
    names = ["estimators"] if figure == "fig13" else ["estimators", "no_estimators"]
    return [(str(CONFIG_FILES[n]), overrides, seed, str(out / "runs" / f"{n}__seed{seed}"))
            for n in names for seed in range(seeds)]


def pretrain(jobs: list[tuple]) -> None:
    """Pretrain (or find) the behaviour modules of the jobs' configs once, before the workers start."""
    from trainers.algorithms.gate.behaviours import load_or_pretrain

    for path, overrides in {(job[0], tuple(job[1])): None for job in jobs}:
        load_or_pretrain(resolve(path, list(overrides), 0))


def run(out: Path, *, seeds: int, workers: int | None, overrides: list[str], eval_trials: int = 500,
        figure: str = "fig13") -> dict:
    out.mkdir(parents=True, exist_ok=True)
    names = ["estimators"] if figure == "fig13" else ["estimators", "no_estimators"]
    jobs = plan(out, seeds=seeds, overrides=overrides, figure=figure)
    pretrain(jobs)
    dirs = run_parallel(train_one, jobs, workers)
    evals = run_parallel(_evaluate, [(d, eval_trials, eps) for d in dirs for eps in (0.0, 1.0)], workers)
    results = {"figure": figure, "window": WINDOW, "trials": resolve(CONFIG_FILES[names[0]], overrides, 0).trials,
               "eval_trials": eval_trials, "configs": {}}
    k = 0
    for n in names:
        recs = [records(out / "runs" / f"{n}__seed{seed}") for seed in range(seeds)]
        entry = {"config": str(CONFIG_FILES[n].relative_to(CONFIGS.parent)), "seeds": list(range(seeds)),
                 "passes": [[r["passes"] for r in rs] for rs in recs]}
        for o in ("success", "failure", "draw"):
            entry[f"{o}_rate"] = [rate_curve([r["outcome"] for r in rs], WINDOW, o) for rs in recs]
        entry["summary"] = summarize(recs)
        ev = {"greedy": [], "random": []}
        for _ in range(seeds):
            ev["greedy"].append(evals[k])
            ev["random"].append(evals[k + 1])
            k += 2
        entry["eval"] = {m: {**{o: float(np.mean([e[o] for e in lst])) for o in ("success", "failure", "draw")},
                             "per_seed": lst} for m, lst in ev.items()}
        results["configs"][n] = entry
    results["checks"] = checks(results)
    write_json(out / "results.json", results)
    plot(results, out)
    (out / f"{figure}.md").write_text(markdown(results), encoding="utf-8")
    return results


def checks(results: dict) -> dict:
    c = results["configs"]
    e = c["estimators"]
    s, ev = e["summary"], e["eval"]
    out = {"success_by_1000_ge_25": {"value": s["success_at_1000"], "ok": s["success_at_1000"] >= 0.25},
           "greedy_eval_ge_45": {"value": ev["greedy"]["success"], "ok": ev["greedy"]["success"] >= 0.45},
           "random_eval_le_10": {"value": ev["random"]["success"], "ok": ev["random"]["success"] <= 0.10},
           "passes_fall_in_second_half": {"value": [s["passes_first_half"], s["passes_second_half"]],
                                          "ok": s["passes_second_half"] < s["passes_first_half"]}}
    if "no_estimators" in c:
        a, b = s["converged_success"], c["no_estimators"]["summary"]["converged_success"]
        out["no_estimators_5_points_lower"] = {"value": [a, b], "ok": b <= a - 0.05}
    return out


def plot(results: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_name = results["figure"]
    colours = {"success": "tab:green", "failure": "tab:red", "draw": "tab:gray"}
    names = list(results["configs"])
    fig, axes = plt.subplots(1, len(names), figsize=(6.5 * len(names), 4), squeeze=False)
    for ax, n in zip(axes[0], names):
        e = results["configs"][n]
        for o, col in colours.items():
            y = np.array(e[f"{o}_rate"])
            x = np.arange(1, y.shape[1] + 1)
            ax.plot(x, y.mean(0), color=col, label=o)
            ax.fill_between(x, y.min(0), y.max(0), color=col, alpha=0.15)
        ax.set(title=f"{LABELS[n]}, 80 % greedy", xlabel="trial", ylabel=f"rate (last {WINDOW} trials)", ylim=(0, 1))
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / f"{fig_name}_rates.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for n in names:
        y = np.array([_moving(p, WINDOW) for p in results["configs"][n]["passes"]])
        x = np.arange(1, y.shape[1] + 1)
        ax.plot(x, y.mean(0), label=LABELS[n])
        ax.fill_between(x, y.min(0), y.max(0), alpha=0.15)
    ax.set(title="passes per episode", xlabel="trial", ylabel=f"passes ({WINDOW}-trial mean)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / f"{fig_name}_passes.png", dpi=110)
    plt.close(fig)


def markdown(results: dict) -> str:
    pct = lambda v: f"{100 * v:.1f} %"  # noqa: E731
    c = results["configs"]
    e = c["estimators"]
    s, ev = e["summary"], e["eval"]
    p = PAPER["estimators"]
    seeds = len(e["seeds"])
    rows = [f"# {results['figure']}: 5-on-4 gate ({seeds} seeds, {results['trials']} trials, "
            f"evaluation {results['eval_trials']} trials per seed)", "",
            "| quantity | ours (mean over seeds) | paper |", "|---|---|---|",
            f"| success, last {WINDOW} trials at trial 900 (80 % greedy) | {pct(s['success_at_900'])} | ≈30 % |",
            f"| success, last {WINDOW} trials at trial 1000 (80 % greedy) | {pct(s['success_at_1000'])} | ≈30 % |",
            f"| converged success (last 300 trials, 80 % greedy) | {pct(s['converged_success'])} | ≈30 % |",
            f"| 100 % greedy: success / failure / draw | {pct(ev['greedy']['success'])} / {pct(ev['greedy']['failure'])} "
            f"/ {pct(ev['greedy']['draw'])} | {' / '.join(pct(v) for v in p['greedy'])} |",
            f"| 100 % random: success / failure / draw | {pct(ev['random']['success'])} / {pct(ev['random']['failure'])} "
            f"/ {pct(ev['random']['draw'])} | {' / '.join(pct(v) for v in p['random'])} |",
            f"| passes per episode, first / second half | {s['passes_first_half']:.2f} / {s['passes_second_half']:.2f} "
            f"| fall after ≈350 trials |"]
    if "no_estimators" in c:
        n = c["no_estimators"]
        rows.append(f"| without estimators: converged success (80 % greedy) | {pct(n['summary']['converged_success'])} "
                    f"| ≈21 % |")
        rows.append(f"| without estimators: 100 % greedy success | {pct(n['eval']['greedy']['success'])} | — |")
    rows += ["", "| check | value | ok |", "|---|---|---|"]
    for name, chk in results["checks"].items():
        rows.append(f"| {name} | {chk['value']} | {'yes' if chk['ok'] else 'no'} |")
    return "\n".join(rows) + "\n"
