"""``mas eval RUN_DIR``: play evaluation trials of a finished run without learning and report rates.

The run folder's ``config.yaml`` says which game and algorithm; the algorithm's ``evaluate`` function
(``trainers.registry``) loads what the run learned (e.g. ``tables.mas``) and plays ``trials``
episodes with learning off. Evaluation episode k is reset with ``eval_episode_seed(seed, k)`` (a
stream disjoint from the training seeds) and ``options={"trial": config.trials + k}``, i.e. as if
the run went on (for the 3-on-1 schedule: the random-side stage).

The last line ``mas eval`` prints is always the JSON object
``{"success": ..., "failure": ..., "draw": ..., "trials": N}`` (rates in 0-1 summing to 1), for
every game and algorithm. Lines before it show, per learning agent, which module it selected
(the module used for most of the trial's decisions) against the opponent's policy in that trial:
for the 3-on-1 passer the interceptor's side (``block_left`` / ``block_right``: the scripted side,
or the learning interceptor's majority action before the kick); for the interceptor the passer's
pass direction (``pass_left`` / ``pass_right``, from where the kicked ball ended up; ``no_pass``).
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from envs import family
from trainers.config import ConfigError, load_config
from trainers.run_dir import OUTCOMES

EVAL_STREAM = 0xE7A1


def eval_episode_seed(seed: int, k: int) -> int:
    """Env seed of evaluation trial ``k`` (disjoint from ``trainers.tabular.episode_seed``)."""
    return int(np.random.SeedSequence((seed, k, EVAL_STREAM)).generate_state(1)[0])


def parse_restrict(items: list[str] | None) -> dict[str, list[int]]:
    """``["passer_0=0,1", "interceptor_0=1"]`` -> ``{"passer_0": [0, 1], "interceptor_0": [1]}``."""
    out: dict[str, list[int]] = {}
    for item in items or []:
        agent, sep, ids = item.partition("=")
        agent = agent.strip()
        try:
            modules = [int(x) for x in ids.split(",")] if ids.strip() else []
        except ValueError:
            modules = []
        if not sep or not agent or not modules or any(m < 0 for m in modules):
            raise ConfigError(f"--restrict {item!r}: expected AGENT=ID[,ID...], e.g. passer_0=0,1")
        if agent in out:
            raise ConfigError(f"--restrict {agent}: given twice")
        out[agent] = sorted(set(modules))
    return out


def check_restrict(restrict: dict[str, list[int]], n_modules: dict[str, int]) -> None:
    """Refuse an unknown agent or module id, naming it (``n_modules``: learner -> its module count)."""
    for agent, ids in restrict.items():
        if agent not in n_modules:
            known = ", ".join(sorted(n_modules)) or "none"
            raise ConfigError(f"--restrict {agent}: unknown agent (learning agents of this run: {known})")
        bad = [k for k in ids if k >= n_modules[agent]]
        if bad:
            raise ConfigError(f"--restrict {agent}={','.join(map(str, ids))}: module {bad[0]} does not exist "
                              f"({agent} has {n_modules[agent]} module(s): 0..{n_modules[agent] - 1})")


def evaluate_run(run_dir: str | Path, trials: int = 500, epsilon: float = 0.0,
                 restrict: dict[str, list[int]] | None = None, seed: int | None = None) -> dict[str, Any]:
    """Evaluate the run in ``run_dir``; returns rates, per-trial records and the module table."""
    from trainers import registry

    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").is_file():
        raise ConfigError(f"{run_dir}: not a run folder (no config.yaml)")
    if trials < 1 or not 0.0 <= epsilon <= 1.0:
        raise ConfigError("--trials must be >= 1 and --epsilon in [0, 1]")
    config = load_config(run_dir / "config.yaml")
    entry = registry.get_algo(config.algo.name)
    if entry.evaluate is None:
        raise ConfigError(f"algo.name: algorithm {config.algo.name!r} has no evaluation")
    seed = config.seed if seed is None else int(seed)
    out = entry.evaluate(config, run_dir, trials=trials, epsilon=epsilon, restrict=dict(restrict or {}),
                         seed=seed)
    return summarize(out["trials"], restrict=restrict or {}, seed=seed, epsilon=epsilon,
                     **{k: v for k, v in out.items() if k != "trials"})


def summarize(per_trial: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    """Outcome rates, and per learner the module-vs-opponent table, of evaluation trial records."""
    n = len(per_trial)
    counts = Counter(t["outcome"] for t in per_trial)
    result: dict[str, Any] = {o: counts[o] / n for o in OUTCOMES}
    result["trials"] = n
    modules: dict[str, dict[str, dict[str, int]]] = {}
    for t in per_trial:
        for agent, info in t.get("learners", {}).items():
            table = modules.setdefault(agent, {})
            row = table.setdefault(str(info["module"]), {})
            label = info.get("opponent", "all")
            row[label] = row.get(label, 0) + 1
    result["modules"] = {a: {m: dict(sorted(r.items())) for m, r in sorted(t.items())} for a, t in modules.items()}
    result["correspondence"] = {a: correspondence(t) for a, t in result["modules"].items()}
    result["per_trial"] = per_trial
    result.update(extra)
    return result


def correspondence(table: dict[str, dict[str, int]]) -> dict[str, Any]:
    """How well the selected module tells the opponent's policy apart.

    ``map``: each module's majority opponent label; ``agreement``: fraction of the labelled trials
    (label not ``no_pass``/``all``) whose module's majority label is the trial's label (1 = the
    modules split exactly along the opponent's policies; a single module used against both gives
    about the share of the commoner policy); ``distinct``: the modules' majority labels differ.
    """
    skip = {"no_pass", "all"}
    mapping, hit, total = {}, 0, 0
    for module, row in table.items():
        labelled = {k: v for k, v in row.items() if k not in skip}
        if labelled:
            best = max(sorted(labelled), key=labelled.get)
            mapping[module] = best
            hit += labelled[best]
            total += sum(labelled.values())
    labels = list(mapping.values())
    return {"map": mapping, "agreement": hit / total if total else None,
            "distinct": len(labels) > 1 and len(set(labels)) == len(labels)}


def rates_json(result: dict[str, Any]) -> str:
    """The last line of ``mas eval``: ``{"success": .., "failure": .., "draw": .., "trials": N}``."""
    return json.dumps({"success": result["success"], "failure": result["failure"], "draw": result["draw"],
                       "trials": result["trials"]})


def report_lines(result: dict[str, Any]) -> list[str]:
    """Human-readable lines: the restriction and, per learner, module vs the opponent's policy."""
    lines = []
    if result.get("restrict"):
        lines.append("restrict: " + ", ".join(f"{a}={','.join(map(str, ids))}"
                                              for a, ids in sorted(result["restrict"].items())))
    for agent, table in result.get("modules", {}).items():
        parts = []
        for module, row in table.items():
            parts.append(f"LM{module}: " + ", ".join(f"{label} {count}" for label, count in row.items()))
        corr = result["correspondence"][agent]
        agree = "" if corr["agreement"] is None else f"  (agreement {corr['agreement']:.2f})"
        lines.append(f"{agent} selected module vs opponent: " + " | ".join(parts) + agree)
    return lines


# ------------------------------------------------------------------- game-specific labels
def opponent_labels(game: str, env, stats, learners) -> dict[str, str]:
    """Per learning agent, the opponent's policy in the trial just played (see the module docstring)."""
    if family(game) != "pass3on1":
        return {}
    labels = {}
    if "passer_0" in learners:
        actions = stats.actions.get("interceptor_0")
        if actions:  # a learning interceptor: its majority macro action before the kick
            labels["passer_0"] = "block_left" if actions[0] >= actions[1] else "block_right"
        else:
            labels["passer_0"] = f"block_{stats.info.get('side', 'none')}"
    if "interceptor_0" in learners:
        by = float(env.world.ball_pos[1])
        labels["interceptor_0"] = ("pass_left" if by > 0 else "pass_right") if stats.passes else "no_pass"
    return labels
