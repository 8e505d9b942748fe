"""Fig. 7 of the paper: success rate (last 50 trials) during learning, four configurations.

Runs ``configs/pass3on1_{multi,mono}_{schedule,noschedule}.yaml`` for seeds 0..K-1 and writes
``results.json``::

    {"figure": "fig7", "window": 50, "stage_boundaries": [250, 500], "trials": 750,
     "configs": {"multi_schedule": {"config": "configs/pass3on1_multi_schedule.yaml", "seeds": [0, 1, 2],
                                    "success_rate": [[...one value per trial...], ...one list per seed],
                                    "stages": {"stage1_end": .., "stage2_mean": .., "stage2_end": ..,
                                               "stage3_mean": ..}, "n_modules": [...per seed]},
                 ...},
     "checks": {...the shape checks (the paper's curves as targets), each true/false...}}

``fig7.png`` (mean over seeds, min-max band, stage boundaries) and ``fig7.md`` (stage means beside
the paper's qualitative result). Stage means: ``stage1_end`` = success rate of the last 50 trials
of stage 1; ``stage2_mean`` / ``stage3_mean`` = fraction of successes over the stage's trials;
``stage2_end`` = rate of the last 50 trials of stage 2.

Each config also gets ``stage3_selection`` (:func:`selection_stats`, per seed and the mean over seeds):
how the gate's choice met the interceptor's side in stage 3. A trial's module is the one its
transitions selected most; a side's own module is the module most of that side's stage-3 trials
played. ``own_share``: the share of stage-3 trials played by their side's own module;
``specialised``: whether the two sides' own modules differ; ``success_own`` / ``success_other``: the
success rate of the trials played by their side's own module / by another one (None without such
trials); ``success_after_same`` / ``success_after_other``: the success rate of the stage-3 trials that
follow one of the same side / of the other (the side is random in stage 3, so a gap between them is what
the previous trial leaves behind, e.g. a gate still on its module). A monolithic learner has own share 1
and is not specialised.

``assigned_at`` (per seed, :func:`assignment_trials`): the trials in which each module after the first
was assigned; ``fig7.md`` counts the seeds that assigned one before the first side switch (the module
assignment rule should wait for the regime change).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from trainers.errors import ConfigError
from trainers.reproduce.common import CONFIGS, ROOT, rate_curve, records, resolve, run_parallel, train_one, write_json

NAMES = ("multi_schedule", "mono_schedule", "multi_noschedule", "mono_noschedule")
LABELS = {"multi_schedule": "multi-module, with schedule", "mono_schedule": "mono-module, with schedule",
          "multi_noschedule": "multi-module, without schedule", "mono_noschedule": "mono-module, without schedule"}
PAPER = {
    "multi_schedule": "high through all three stages",
    "mono_schedule": "like multi in stage 1, drops in stage 2, ~50 % in stage 3",
    "multi_noschedule": "worst curve (inconsistent module selection)",
    "mono_noschedule": "below the scheduled ones, worse after ~200 trials",
}
WINDOW = 50


def config_path(name: str) -> Path:
    return CONFIGS / f"pass3on1_{name}.yaml"


def stage_stats(outs: list[str], stage: int) -> dict[str, float]:
    s = np.asarray([o == "success" for o in outs], dtype=float)
    b1, b2 = stage, 2 * stage
    return {"stage1_end": float(s[max(0, b1 - WINDOW):b1].mean()),
            "stage2_mean": float(s[b1:b2].mean()) if len(s) > b1 else float("nan"),
            "stage2_end": float(s[max(b1, b2 - WINDOW):b2].mean()) if len(s) > b1 else float("nan"),
            "stage3_mean": float(s[b2:].mean()) if len(s) > b2 else float("nan")}


def assignment_trials(recs: list[dict], agent: str = "passer_0") -> list[int]:
    """The trials (0-based) whose record first shows each module after the first: when it was assigned."""
    out, have = [], 1
    for r in recs:
        n = r.get(agent, {}).get("n_modules", 1)
        out += [r["trial"]] * max(0, n - have)
        have = max(have, n)
    return out


def selection_stats(recs: list[dict], start: int, agent: str = "passer_0") -> dict | None:
    """Module choice against the interceptor's side over the trials from ``start`` that record a side
    (see the module docstring); None when there are none."""
    trials = [(r["side"], r[agent]["module"], r["outcome"] == "success") for r in recs[start:] if "side" in r]
    if not trials:
        return None
    own = {}
    for side in sorted({t[0] for t in trials}):
        modules = [m for sd, m, _ in trials if sd == side]
        own[side] = max(sorted(set(modules)), key=modules.count)   # ties to the lower module index
    hits = [ok for side, m, ok in trials if m == own[side]]
    misses = [ok for side, m, ok in trials if m != own[side]]
    after = {True: [], False: []}          # by whether the trial before was of the same side
    for (side_before, _, _), (side, _, ok) in zip(trials, trials[1:]):
        after[side == side_before].append(ok)
    rate = lambda xs: sum(xs) / len(xs) if xs else None  # noqa: E731
    return {"own_module": own, "own_share": len(hits) / len(trials), "specialised": len(set(own.values())) > 1,
            "success_own": rate(hits), "success_other": rate(misses),
            "success_after_same": rate(after[True]), "success_after_other": rate(after[False])}


def _mean_selection(per_seed: list) -> dict | None:
    seeds = [s for s in per_seed if s is not None]
    if not seeds:
        return None
    mean = lambda k: (float(np.mean([s[k] for s in seeds if s[k] is not None]))  # noqa: E731
                      if any(s[k] is not None for s in seeds) else None)
    return {"own_share": mean("own_share"), "specialised_seeds": sum(s["specialised"] for s in seeds),
            "success_own": mean("success_own"), "success_other": mean("success_other"),
            "success_after_same": mean("success_after_same"), "success_after_other": mean("success_after_other"),
            "per_seed": per_seed}


MIN_STAGE = 10   # trials per stage below which a stage's rates say nothing


def fit_stages(overrides: list[str]) -> list[str]:
    """``overrides`` with the schedule's stages fitted to the trials: a run shorter than its three stages
    (``--set trials=60``) gets stages of a third of it, announced; a run too short for that, or whose given
    ``schedule_stage`` leaves a stage empty, is refused with one line."""
    first = resolve(config_path(NAMES[0]), overrides, 0)
    stage = int(first.game.options.get("schedule_stage", 250))
    if first.trials >= 3 * stage:
        return overrides
    if any(o.startswith("game.options.schedule_stage=") for o in overrides):
        raise ConfigError(f"fig7: trials={first.trials} leaves stage 3 of schedule_stage={stage} empty; give "
                          f"trials >= {3 * stage} or a schedule_stage <= {first.trials // 3}")
    if first.trials < 3 * MIN_STAGE:
        raise ConfigError(f"fig7: trials={first.trials} is too short for the schedule's three stages; give "
                          f"trials >= {3 * MIN_STAGE}")
    print(f"mas reproduce fig7: {first.trials} trials, so the schedule's stages are {first.trials // 3} trials "
          f"each instead of {stage} (game.options.schedule_stage)", file=sys.stderr)
    return [*overrides, f"game.options.schedule_stage={first.trials // 3}"]


def plan(out: Path, *, seeds: int, overrides: list[str]) -> list[tuple]:
    """The training runs of the figure: ``train_one`` jobs (config, overrides, seed, run folder)."""
    overrides = fit_stages(overrides)
    return [(str(config_path(n)), overrides, seed, str(out / "runs" / f"{n}__seed{seed}"))
            for n in NAMES for seed in range(seeds)]


def run(out: Path, *, seeds: int, workers: int | None, overrides: list[str]) -> dict:
    jobs = plan(out, seeds=seeds, overrides=overrides)
    overrides = jobs[0][1]
    out.mkdir(parents=True, exist_ok=True)
    run_parallel(train_one, jobs, workers)
    first = resolve(config_path(NAMES[0]), overrides, 0)
    stage = int(first.game.options.get("schedule_stage", 250))
    results = {"figure": "fig7", "window": WINDOW, "stage_boundaries": [stage, 2 * stage],
               "trials": first.trials, "configs": {}}
    for n in NAMES:
        curves, stats, modules, selection, assigned = [], [], [], [], []
        for seed in range(seeds):
            recs = records(out / "runs" / f"{n}__seed{seed}")
            outs = [r["outcome"] for r in recs]
            curves.append([round(v, 4) for v in rate_curve(outs, WINDOW)])
            stats.append(stage_stats(outs, stage))
            modules.append(recs[-1].get("passer_0", {}).get("n_modules"))
            selection.append(selection_stats(recs, 2 * stage))
            assigned.append(assignment_trials(recs))
        mean = {k: float(np.mean([s[k] for s in stats])) for k in stats[0]}
        sd = {k: float(np.std([s[k] for s in stats])) for k in stats[0]}
        results["configs"][n] = {"config": str(config_path(n).relative_to(ROOT)), "seeds": list(range(seeds)),
                                 "success_rate": curves, "stages": mean, "stages_sd": sd,
                                 "stages_per_seed": stats, "n_modules": modules, "assigned_at": assigned,
                                 "stage3_selection": _mean_selection(selection)}
    results["checks"] = checks({n: results["configs"][n]["stages"] for n in NAMES})
    write_json(out / "results.json", results)
    plot(results, out / "fig7.png")
    (out / "fig7.md").write_text(markdown(results), encoding="utf-8")
    print(f"mas reproduce fig7: {out / 'results.json'}, {out / 'fig7.png'}, {out / 'fig7.md'}")
    return results


def checks(st: dict[str, dict[str, float]]) -> dict[str, bool]:
    """The Fig. 7 shape checks, on the means over seeds: the paper's curves as quantitative targets."""
    ms, os_, mn, on = (st[n] for n in NAMES)
    return {
        "stage1_both_scheduled_ge_60": ms["stage1_end"] >= 0.6 and os_["stage1_end"] >= 0.6,
        "stage2_multi_recovers_above_mono": ms["stage2_mean"] > os_["stage2_mean"],
        "stage3_multi_ge_mono_plus_15": ms["stage3_mean"] >= os_["stage3_mean"] + 0.15,
        "stage3_mono_schedule_near_50": abs(os_["stage3_mean"] - 0.5) <= 0.15,
        "stage3_multi_noschedule_lowest": mn["stage3_mean"] < min(ms["stage3_mean"], os_["stage3_mean"],
                                                                  on["stage3_mean"]),
    }


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    styles = {"multi_schedule": ("tab:red", "-"), "mono_schedule": ("tab:blue", "-"),
              "multi_noschedule": ("tab:red", "--"), "mono_noschedule": ("tab:blue", "--")}
    for n, data in results["configs"].items():
        curves = np.asarray(data["success_rate"]) * 100
        x = np.arange(1, curves.shape[1] + 1)
        colour, ls = styles[n]
        ax.plot(x, curves.mean(axis=0), color=colour, ls=ls, lw=1.5,
                label=f"{LABELS[n]} (n={len(curves)})")
        if len(curves) > 1:
            ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=colour, alpha=0.12, lw=0)
    for b in results["stage_boundaries"]:
        ax.axvline(b, color="grey", lw=0.8, ls=":")
    ymax = 100
    b1, b2 = results["stage_boundaries"]
    for x, text in ((b1 / 2, "stage 1: right"), ((b1 + b2) / 2, "stage 2: left"),
                    ((b2 + results["trials"]) / 2, "stage 3: random")):
        ax.text(x, ymax * 0.97, text, ha="center", va="top", fontsize=8, color="grey")
    ax.set(xlabel="trial", ylabel="success rate of the last 50 trials [%]", ylim=(0, ymax),
           xlim=(0, results["trials"]), title="Fig. 7: success rates during learning (mean, min-max over seeds)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown(results: dict) -> str:
    b1, b2 = results["stage_boundaries"]
    lines = ["# Fig. 7 reproduction: success rate (last 50 trials) during learning", "",
             f"Stages: 1 = trials 1-{b1} (interceptor blocks right; 'without schedule': random side from the "
             f"start), 2 = {b1 + 1}-{b2} (blocks left), 3 = {b2 + 1}-{results['trials']} (random side). "
             "Values: mean ± sd over seeds, in %.", "",
             "| configuration | paper (qualitative) | end of stage 1 | stage 2 mean | end of stage 2 | "
             "stage 3 mean | modules at end |",
             "|---|---|---|---|---|---|---|"]
    for n, data in results["configs"].items():
        m, s = data["stages"], data["stages_sd"]
        cell = lambda k: f"{100 * m[k]:.1f} ± {100 * s[k]:.1f}"  # noqa: E731
        lines.append(f"| {LABELS[n]} | {PAPER[n]} | {cell('stage1_end')} | {cell('stage2_mean')} | "
                     f"{cell('stage2_end')} | {cell('stage3_mean')} | {data['n_modules']} |")
    pct = lambda v: "-" if v is None else f"{100 * v:.1f}"  # noqa: E731
    lines += ["", "Module choice in stage 3 against the interceptor's side (mean over seeds, %; a trial's "
              "module: the one it selected most; a side's own module: the one most of its trials played):", "",
              "| configuration | trials on the side's own module | seeds whose sides have different modules | "
              "success on the own module | success on another | success after a trial of the same side | "
              "after one of the other side |", "|---|---|---|---|---|---|---|"]
    for n, data in results["configs"].items():
        sel = data.get("stage3_selection")
        if sel is not None:
            lines.append(f"| {LABELS[n]} | {pct(sel['own_share'])} | {sel['specialised_seeds']} of "
                         f"{len(data['seeds'])} | {pct(sel['success_own'])} | {pct(sel['success_other'])} | "
                         f"{pct(sel['success_after_same'])} | {pct(sel['success_after_other'])} |")
    lines += ["", "Module assignment (trials in which a second module was assigned, per seed):", ""]
    for n, data in results["configs"].items():
        if n.startswith("multi"):
            firsts = [a[0] for a in data["assigned_at"] if a]
            never = f"none in {len(data['seeds']) - len(firsts)} of {len(data['seeds'])} seeds"
            if n.endswith("_noschedule"):
                lines.append(f"- {LABELS[n]}: {data['assigned_at']}; {never}")
            else:
                lines.append(f"- {LABELS[n]}: {data['assigned_at']}; before the side switch (trial {b1 + 1}) in "
                             f"{sum(t < b1 for t in firsts)} of {len(data['seeds'])} seeds, {never}")
    lines += ["", "Shape checks (means over seeds):", ""]
    lines += [f"- {k}: {'yes' if v else 'NO'}" for k, v in results["checks"].items()]
    return "\n".join(lines) + "\n"
