"""``mas reproduce neural``: the tabular gate against the neural gate on the same 5-on-4 game.

Three learners over the same pretrained behaviour modules, ``--seeds`` seeds each, in parallel worker
processes (finished runs of the same resolved config are reused): the tabular gate
(``configs/offense5on4.yaml``), the neural gate on the 9 state values (``offense5on4_neural.yaml``,
the tabular gate's budget) and the neural gate on the passer's raw observation
(``offense5on4_neural_raw.yaml``, ``raw_factor`` times the tabular gate's budget: the learner of the
paper's comparison, Kalyanakrishnan et al. 2006, ~30,000 trials for ~30 %). ``--game-version N``
plays ``offense5on4_vN`` (v0: ``offense5on4``), refused if that game is not registered.

Writes into ``DIR`` what :mod:`trainers.reproduce.compare` writes (``compare.png``, ``.md``, ``.json``)
and ``neural.md`` / ``neural.json``: the ratio of trials to the same success, raw observation against
state values (the paper: ~30x, 900 against 30,000 trials). The level is the values learner's final
training success (its curve's last value, mean over seeds) times ``LEVEL_SHARE``, so that both
curves can reach it; if the raw learner does not, the ratio is a lower bound (its budget over the
values learner's trials).
"""

from __future__ import annotations

from pathlib import Path

from trainers.errors import ConfigError
from trainers.reproduce.common import CONFIGS, resolve, run_parallel, train_one, write_json
from trainers.reproduce.compare import compare, interval, trials_to

LEARNERS = {"tabular": "offense5on4.yaml", "values": "offense5on4_neural.yaml", "raw": "offense5on4_neural_raw.yaml"}
LEVEL_SHARE = 0.9
PAPER_RATIO = 30_000 / 900


def game_name(version: int) -> str:
    """``offense5on4_v{version}`` (v0 is registered as ``offense5on4``); ``ConfigError`` if absent."""
    from envs import GAMES

    name = f"offense5on4_v{version}"
    if name in GAMES:
        return name
    if version == 0 and "offense5on4" in GAMES:
        return "offense5on4"
    raise ConfigError(f"--game-version {version}: no game {name!r}; available games: {', '.join(sorted(GAMES))}")


def ratio(groups: dict, window: int = 100) -> dict:
    """Trials to the same training success, raw against values (see the module docstring)."""
    values, raw = groups["values"], groups["raw"]
    level = LEVEL_SHARE * values["final_train_success"]
    t_values, t_raw = trials_to(values["curve_mean"], level, window), trials_to(raw["curve_mean"], level, window)
    out = {"level": level, "trials_values": t_values, "trials_raw": t_raw, "raw_budget": raw["trials"],
           "paper_ratio": PAPER_RATIO}
    if not t_values or level <= 0:   # no success to compare at
        out.update(ratio=None, bound=None)
    elif t_raw is None:
        out.update(ratio=raw["trials"] / t_values, bound="lower")   # raw never got there within its budget
    else:
        out.update(ratio=t_raw / t_values, bound=None)
    return out


def _baseline(config_path: str, sets: list[str], name: str, trials: int, seed: int, cache: str) -> float:
    """Greedy success of baseline ``name`` on the evaluation trials of seed ``seed``, cached in ``cache``
    by (config, baseline, seed, trials) (a worker-process entry point)."""
    import hashlib
    import json

    from trainers.algorithms.gate.baselines import evaluate_baseline
    from trainers.schema import dump_config

    config = resolve(config_path, sets, seed)
    key = hashlib.sha256(f"{dump_config(config)}|{name}|{trials}".encode()).hexdigest()[:16]
    path = Path(cache) / f"baseline-{name.replace(' ', '_')}-seed{seed}-{key}.json"
    if not path.is_file():
        write_json(path, evaluate_baseline(config, name, trials=trials, seed=seed))
    return json.loads(path.read_text(encoding="utf-8"))["success"]


def checks(greedy: dict, baselines: dict) -> dict:
    """The neural gate on the values learns: its 95 % interval over seeds lies above each baseline's."""
    low = greedy["values"]["ci95"][0]
    return {f"values_above_{name.replace(' ', '_')}": {"value": [low, b["ci95"][1]], "ok": low > b["ci95"][1]}
            for name, b in baselines.items()}


def plan(out: Path, *, seeds: int, overrides: list[str], game_version: int | None = None,
         raw_factor: int = 10, tabular_runs: Path | None = None) -> list[tuple]:
    """The training runs of the comparison: ``train_one`` jobs (config, overrides, seed, run folder), the
    longest first, so the pool's last minutes are not one raw run alone. ``tabular_runs``: a folder whose
    ``estimators__seed<k>`` runs are the tabular gate's (``mas reproduce all``: Fig. 15's)."""
    sets = list(overrides)
    if game_version is not None:
        sets.append(f"game.name={game_name(game_version)}")
    game = resolve(CONFIGS / LEARNERS["tabular"], sets, 0).game.name
    budget = resolve(CONFIGS / LEARNERS["tabular"], sets, 0).trials
    per = {"tabular": sets, "values": sets, "raw": [*sets, f"trials={raw_factor * budget}"]}
    def folder(n: str, seed: int) -> Path:
        if n == "tabular" and tabular_runs is not None:
            return Path(tabular_runs) / f"estimators__seed{seed}"
        return out / "runs" / f"{n}__{game}__seed{seed}"

    return [(str(CONFIGS / LEARNERS[n]), per[n], seed, str(folder(n, seed)))
            for n in ("raw", "values", "tabular") for seed in range(seeds)]


def run(out: Path, *, seeds: int, workers: int | None, overrides: list[str], eval_trials: int = 500,
        game_version: int | None = None, raw_factor: int = 10, tabular_runs: Path | None = None) -> dict:
    from trainers.algorithms.gate.behaviours import load_or_pretrain

    jobs = plan(out, seeds=seeds, overrides=overrides, game_version=game_version, raw_factor=raw_factor,
                tabular_runs=tabular_runs)
    sets = jobs[-1][1]   # the tabular gate's
    game = resolve(CONFIGS / LEARNERS["tabular"], sets, 0).game.name
    budget = resolve(CONFIGS / LEARNERS["tabular"], sets, 0).trials
    load_or_pretrain(resolve(CONFIGS / LEARNERS["tabular"], sets, 0))   # once, before the workers start
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n in ("raw", "values", "tabular") for _ in range(seeds)]
    dirs = run_parallel(train_one, jobs, workers)
    result = compare(dirs, out, eval_trials=eval_trials, workers=workers,
                     title=f"5-on-4 ({game}): tabular gate against the neural gate")
    group_of = {d: g for g in result["groups"] for d in g["run_dirs"]}
    by = {n: group_of[d] for n, d in zip(names, dirs)}
    from trainers.algorithms.gate.baselines import BASELINES

    base_jobs = [(str(CONFIGS / LEARNERS["tabular"]), sets, name, eval_trials, seed, str(out / "evals"))
                 for name in BASELINES for seed in range(seeds)]
    got = run_parallel(_baseline, base_jobs, workers)
    baselines = {name: interval([v for job, v in zip(base_jobs, got) if job[2] == name]) for name in BASELINES}
    greedy = {n: by[n]["greedy_success"] for n in LEARNERS}
    summary = {"game": game, "seeds": seeds, "budget": budget, "raw_factor": raw_factor,
               "ratio": ratio(by, result["window"]), "greedy": greedy, "baselines": baselines,
               "checks": checks(greedy, baselines),
               "trials_to": {n: by[n]["trials_to"] for n in LEARNERS}}
    write_json(out / "neural.json", summary)
    (out / "neural.md").write_text(markdown(summary, (out / "compare.md").read_text(encoding="utf-8")),
                                   encoding="utf-8")
    return summary


def markdown(summary: dict, table: str) -> str:
    r = summary["ratio"]
    if r["ratio"] is None:
        line = "The values learner's training curve ended at no success to compare at: no ratio."
    else:
        bound = "at least " if r["bound"] == "lower" else ""
        raw = f"{r['trials_raw']}" if r["trials_raw"] is not None else f"not within its {r['raw_budget']}"
        line = (f"Trials to {100 * r['level']:.1f} % training success: state values {r['trials_values']}, raw "
                f"observation {raw}: ratio {bound}{r['ratio']:.1f}x (the paper: ~{r['paper_ratio']:.0f}x, "
                f"900 against 30,000 trials).")
    pct = lambda v: f"{100 * v:.1f} %"  # noqa: E731
    base = "\n".join(f"| {name} | {pct(b['mean'])} ± {pct(b['se'])} | {pct(b['ci95'][0])} – {pct(b['ci95'][1])} |"
                     for name, b in summary["baselines"].items())
    ok = "\n".join(f"| {name} | {chk['value'][0]:.3f} > {chk['value'][1]:.3f} | {'yes' if chk['ok'] else 'no'} |"
                   for name, chk in summary["checks"].items())
    return (f"# Tabular gate against the neural gate, {summary['game']} ({summary['seeds']} seeds; tabular and "
            f"values {summary['budget']} trials, raw {summary['raw_factor'] * summary['budget']})\n\n"
            f"{table}\n{line}\n\nBaselines on the same evaluation trials (greedy success over seeds):\n\n"
            f"| baseline | mean ± se | 95 % interval |\n|---|---|---|\n{base}\n\n"
            f"| check: values learner's 95 % interval above | lower bound > baseline's upper | ok |\n|---|---|---|\n{ok}\n")
