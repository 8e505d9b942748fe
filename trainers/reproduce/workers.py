"""Worker-count invariance of distributed training: the same config and seeds on 0, 1, 2, 4 workers.

``mas reproduce workers --out DIR [--seeds K] [--set ...]`` trains ``configs/pass3on1_multi_schedule.yaml``
(Fig. 7's multi-module curve; ``--config`` picks another) for seeds ``0..K-1`` with

* ``--workers 0`` — the single-process run in the driver, no Ray (the baseline);
* ``--workers 1`` — one Ray worker (the default ``max_staleness`` is 0 there: the sequential schedule;
  it differs from ``--workers 0`` in drawing each trial's action noise from its own stream, see
  :func:`trainers.algorithms.modular.plugin.trial_rng`, and in leaving module assignment to the learner);
* ``--workers 2`` and ``--workers 4`` — the default schedule (:meth:`trainers.distributed.Options.schedule`:
  batch 8 and staleness 8 on 2 workers, batch 1 and staleness 3 on 4), so trials are played on tables
  that lack up to that many earlier trials. ``batch=B`` runs every count at ``--batch B`` instead
  (staleness ``(N - 1) * B``).

All runs share one embedded Ray (``num_cpus`` = the largest worker count: four workers share this
machine's cores, which costs time, not results). Writes into ``DIR``:

* ``results.json``::

    {"experiment": "workers", "config": "configs/...", "workers": [0, 1, 2, 4], "window": 50,
     "runs": {"0": {"success_rate": [[...per trial...] per seed], "stages": {...mean over seeds...},
                    "stages_per_seed": [...], "batch": null, "max_staleness": 0}, "1": ..., ...},
     "checks": {"<N>_<stage>_within_noise": true, ...}}

  with the stage statistics of :func:`trainers.reproduce.fig7.stage_stats`;
* ``workers.png``: the mean success-rate curve (last 50 trials) per worker count, min-max band over seeds;
* ``workers.md``: the stage means per worker count and the difference from ``--workers 0``.

"Within noise": for each stage statistic, ``|mean_N - mean_0| <= max(0.05, 2 * sqrt(sd_N^2 / K + sd_0^2 / K))``,
i.e. two standard errors of the difference of the means over ``K`` seeds (at least 5 points).
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import numpy as np

from trainers.reproduce.common import CONFIGS, ROOT, rate_curve, records, resolve, write_json
from trainers.reproduce.fig7 import WINDOW, stage_stats

WORKER_COUNTS = (0, 1, 2, 4)
DEFAULT_CONFIG = CONFIGS / "pass3on1_multi_schedule.yaml"


def train(config, run_dir: Path, workers: int, batch: int | None) -> None:
    """One run of ``config`` on ``workers`` workers into ``run_dir`` (skipped when already finished)."""
    from trainers import registry, run_dir as rd
    from trainers.distributed import Options, train as train_run
    from trainers.reproduce.common import finished

    if finished(run_dir, config):
        return
    if run_dir.exists():
        shutil.rmtree(run_dir)
    path = rd.make_run_dir(config, run_dir)
    with rd.MetricsLogger(path, tensorboard=config.logging.tensorboard, log_every=config.logging.log_every) as log:
        train_run(registry.get_algo(config.algo.name), config, rd.RunContext(path, log),
                  Options(workers=workers, batch=batch, checkpoint_every=0))


def run(out: Path, *, seeds: int, overrides: list[str], config_path: Path | None = None,
        worker_counts=WORKER_COUNTS, batch: int | None = None) -> dict:
    import ray

    config_path = Path(config_path or DEFAULT_CONFIG)
    out.mkdir(parents=True, exist_ok=True)
    first = resolve(config_path, overrides, 0)
    stage = int(first.game.options.get("schedule_stage", 250))
    started = not ray.is_initialized()
    if started and any(worker_counts):
        from trainers.distributed.ray_pool import runtime_env

        ray.init(address="local", num_cpus=max(worker_counts), runtime_env=runtime_env(),
                 include_dashboard=False, log_to_driver=False)
    try:
        for n in worker_counts:
            for seed in range(seeds):
                train(resolve(config_path, overrides, seed), out / "runs" / f"workers{n}__seed{seed}", n, batch)
                print(f"mas reproduce workers: N={n} seed {seed} done", file=sys.stderr, flush=True)
    finally:
        if started and ray.is_initialized():
            ray.shutdown()
    from trainers.distributed import Options

    results = {"experiment": "workers", "config": _display(config_path), "workers": list(worker_counts),
               "window": WINDOW, "trials": first.trials, "stage_boundaries": [stage, 2 * stage],
               "runs": {}}
    for n in worker_counts:
        curves, stats = [], []
        for seed in range(seeds):
            outs = [r["outcome"] for r in records(out / "runs" / f"workers{n}__seed{seed}")]
            curves.append([round(v, 4) for v in rate_curve(outs, WINDOW)])
            stats.append(stage_stats(outs, stage))
        results["runs"][str(n)] = {
            "success_rate": curves, "stages_per_seed": stats,
            "stages": {k: float(np.mean([s[k] for s in stats])) for k in stats[0]},
            "stages_sd": {k: float(np.std([s[k] for s in stats], ddof=1)) if seeds > 1 else 0.0 for k in stats[0]},
            **dict(zip(("batch", "max_staleness"), Options(batch=batch).schedule(n) if n else (None, 0)))}
    results["checks"] = checks(results, seeds)
    write_json(out / "results.json", results)
    plot(results, out / "workers.png")
    (out / "workers.md").write_text(markdown(results), encoding="utf-8")
    print(f"mas reproduce workers: {out / 'results.json'}, {out / 'workers.png'}, {out / 'workers.md'}")
    return results


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def tolerance(sd_a: float, sd_b: float, seeds: int) -> float:
    return max(0.05, 2 * math.sqrt((sd_a ** 2 + sd_b ** 2) / seeds))


def checks(results: dict, seeds: int) -> dict[str, bool]:
    """Each worker count's stage means against ``--workers 0``'s, within two standard errors."""
    base = results["runs"].get("0") or results["runs"][str(results["workers"][0])]
    out = {}
    for n, data in results["runs"].items():
        if data is base:
            continue
        for k, v in data["stages"].items():
            if math.isnan(v) or math.isnan(base["stages"][k]):
                continue
            out[f"{n}_{k}_within_noise"] = abs(v - base["stages"][k]) <= tolerance(
                data["stages_sd"][k], base["stages_sd"][k], seeds)
    return out


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    colours = ["black", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
    for i, (n, data) in enumerate(results["runs"].items()):
        curves = np.asarray(data["success_rate"]) * 100
        x = np.arange(1, curves.shape[1] + 1)
        label = "in-process (--workers 0)" if n == "0" else f"{n} Ray worker{'s' if n != '1' else ''} " \
                                                            f"(staleness <= {data['max_staleness']})"
        ax.plot(x, curves.mean(axis=0), color=colours[i % len(colours)], lw=1.4, label=label)
        if len(curves) > 1:
            ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=colours[i % len(colours)],
                            alpha=0.08, lw=0)
    for b in results["stage_boundaries"]:
        if b < results["trials"]:
            ax.axvline(b, color="grey", lw=0.8, ls=":")
    seeds = len(next(iter(results["runs"].values()))["success_rate"])
    ax.set(xlabel="trial", ylabel="success rate of the last 50 trials [%]", ylim=(0, 100), xlim=(0, results["trials"]),
           title=f"{results['config']}: the same seeds on 0, 1, 2, 4 workers (mean, min-max over {seeds} seeds)")
    ax.title.set_fontsize(9)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown(results: dict) -> str:
    base = results["runs"].get("0")
    names = list(next(iter(results["runs"].values()))["stages"])
    lines = [f"# Worker-count invariance: {results['config']}", "",
             "Success in % (mean ± sd over seeds) per stage; batch = trials per remote call; "
             "Δ = difference from the in-process run (--workers 0).", "",
             "| workers | batch | max staleness | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
    for n, data in results["runs"].items():
        cells = []
        for k in names:
            m, s = data["stages"][k], data["stages_sd"][k]
            cell = f"{100 * m:.1f} ± {100 * s:.1f}"
            if base is not None and data is not base:
                cell += f" (Δ {100 * (m - base['stages'][k]):+.1f})"
            cells.append(cell)
        lines.append(f"| {n} | {data['batch'] or '-'} | {data['max_staleness']} | " + " | ".join(cells) + " |")
    lines += ["", "Within noise (|Δ| <= max(5, 2 standard errors of the difference)):", ""]
    lines += [f"- {k}: {'yes' if v else 'NO'}" for k, v in results["checks"].items()]
    return "\n".join(lines) + "\n"
