"""The calibration protocol of docs/calibration.md, as data: what is fitted, to what, and what is held out.

A ``Protocol`` names the game, the config a measurement trains, its budgets, the fit target (the only
numbers the chooser reads), the coarse grid and the fine star's steps. The held-out checks are claim ids of
:mod:`trainers.reproduce.claims` and experiments of ``mas reproduce all``; only
:mod:`trainers.calibrate.heldout` reads them.
"""

from __future__ import annotations

import dataclasses
import importlib
import itertools
import json
from dataclasses import dataclass, field
from typing import Any

from trainers.reproduce.common import CONFIGS

Point = dict[str, Any]   # game option -> value


@dataclass(frozen=True)
class Budget:
    trials: int                   # training trials per (point, seed)
    eval_trials: int              # evaluation trials per evaluation mode
    seeds: int                    # fit seeds 0..seeds-1
    heldout_seeds: int            # held-out seeds 0..heldout_seeds-1
    heldout_eval_trials: int
    extra: tuple[str, ...] = ()   # --set overrides of every fit run (the tiny grid's small pretraining)
    heldout_extra: tuple[str, ...] = ()


@dataclass(frozen=True)
class Protocol:
    game: str                              # the family: pass3on1 | offense5on4
    config: str                            # what one measurement trains
    target: dict[str, float]               # fit target: rate name -> rate (0-1)
    target_text: str
    coarse: tuple[Point, ...]
    fine_steps: dict[str, float]           # parameter -> step of the fine star around the coarse best
    budgets: dict[str, Budget]
    evaluations: dict[str, float] = field(default_factory=dict)   # eval mode -> epsilon
    heldout_experiments: tuple[str, ...] = ()
    heldout_claims: tuple[str, ...] = ()
    neighbour_claims: tuple[str, ...] = ()  # reported beside the held-out ones, but close to the fit target
    tolerance_pp: float = 5.0

    @property
    def name(self) -> str:
        return f"{self.game}_v1"


def grid(**axes: list) -> tuple[Point, ...]:
    """The product of the axes, first axis slowest; an axis value that is a dict sets several options."""
    points = []
    for combo in itertools.product(*axes.values()):
        point: Point = {}
        for key, value in zip(axes, combo):
            point.update(value if isinstance(value, dict) else {key: value})
        points.append(point)
    return tuple(points)


SHOT_RULES = [{"shot_rule": "range", "shot_range": 10.0}, {"shot_rule": "range", "shot_range": 14.0},
              {"shot_rule": "clear_line", "shot_range": 14.0}, {"shot_rule": "clear_line", "shot_range": None}]

OFFENSE = Protocol(
    game="offense5on4", config=str(CONFIGS / "offense5on4.yaml"),
    target={"greedy_success": 0.55, "greedy_failure": 0.35, "greedy_draw": 0.10,
            "random_success": 0.02, "random_failure": 0.97, "random_draw": 0.01},
    target_text="Fig. 13(b): 100 % greedy 55 / 35 / 10 %, 100 % random 2 / 97 / 1 % (success / failure / draw)",
    coarse=grid(defense_speed=[1.5, 1.25, 1.0], shot=SHOT_RULES, mark_gap=[0.8, 1.4]),
    fine_steps={"defense_speed": 0.125, "mark_gap": 0.3, "kick_speed": 1.0},
    evaluations={"greedy": 0.0, "random": 1.0},
    budgets={"default": Budget(trials=1500, eval_trials=200, seeds=3, heldout_seeds=5, heldout_eval_trials=300),
             "tiny": Budget(trials=12, eval_trials=4, seeds=2, heldout_seeds=2, heldout_eval_trials=4,
                            extra=("algo.pretrain.trials=30",),
                            heldout_extra=("trials=1100", "algo.pretrain.trials=30"))},
    heldout_experiments=("fig15",),
    heldout_claims=("fig13_curve", "fig15_estimators", "fig13_passes"),
    neighbour_claims=("fig13_greedy", "fig13_random"),
)

PASSING = Protocol(
    game="pass3on1", config=str(CONFIGS / "duel1v1.yaml"),
    target={"success": 0.276, "failure": 0.373, "draw": 0.251},
    target_text="Table 1, both switching: passer success / interceptor success / draw 27.6 / 37.3 / 25.1 %",
    coarse=grid(block_fraction=[0.35, 0.3, 0.25, 0.2], interceptor_speed=[1.5, 1.75, 2.0]),
    fine_steps={"block_fraction": 0.025, "interceptor_speed": 0.125},
    evaluations={"": 0.0},
    budgets={"default": Budget(trials=1500, eval_trials=300, seeds=3, heldout_seeds=5, heldout_eval_trials=300),
             "tiny": Budget(trials=12, eval_trials=4, seeds=2, heldout_seeds=1, heldout_eval_trials=4,
                            heldout_extra=("trials=30",))},
    heldout_experiments=("table1", "fig7"),
    heldout_claims=("table1_passer_switches", "table1_interceptor_switches", "fig7_stage1", "fig7_stage2",
                    "fig7_mono50", "fig7_gap", "fig7_noschedule"),
)


def _options_class(protocol: Protocol, version: int = 1):
    import envs

    name = protocol.name if version == 1 else protocol.name.replace("_v1", f"_v{version}")
    return importlib.import_module(envs.GAMES[name]).parallel_env().Options


def base(protocol: Protocol) -> dict[str, Any]:
    """What a measurement plays for every option that its point does not set: v0's value ("everything not
    listed as fitted stays at v0's value"), and v1's own default for an option that only v1 has. Read off
    v0's game, since v1's defaults are the calibration's last choice, and the protocol must not move with
    them."""
    v0 = _options_class(protocol, version=0)   # v0 holds some as plain class attributes, not fields
    return {f.name: getattr(v0, f.name, f.default) for f in dataclasses.fields(_options_class(protocol))}


def options_at(protocol: Protocol, point: Point) -> Point:
    """The v1 options that play ``point``: the point, plus each option where :func:`base` differs from v1's
    default, so that a measurement does not depend on v1's current defaults."""
    v1 = {f.name: f.default for f in dataclasses.fields(_options_class(protocol))}
    pinned = {k: v for k, v in base(protocol).items() if k not in point and v != v1[k]}
    return {**pinned, **point}


def option_sets(protocol: Protocol, point: Point | None) -> list[str]:
    """``--set`` overrides ``game.options.K=V`` of :func:`options_at`; none for v0 (``point`` None)."""
    options = {} if point is None else options_at(protocol, point)
    return [f"game.options.{k}={json.dumps(v)}" for k, v in options.items()]


def in_range(protocol: Protocol, key: str, value: Any) -> bool:
    bounds = {f.name: f for f in dataclasses.fields(_options_class(protocol))}[key].metadata.get("range")
    return bounds is None or value is None or bounds[0] <= value <= bounds[1]


PROTOCOLS = {p.game: p for p in (OFFENSE, PASSING)}


def coarse_points(protocol: Protocol, grid_name: str) -> list[Point]:
    """The coarse grid; the tiny grid is its first two points."""
    points = list(protocol.coarse)
    return points[:2] if grid_name == "tiny" else points


def fine_points(protocol: Protocol, best: Point, grid_name: str) -> list[Point]:
    """The star around ``best``: each fine parameter at -step and +step, one at a time, inside its range
    (v1's own), points already in the coarse grid left out. The tiny grid has no fine stage."""
    if grid_name == "tiny":
        return []
    fixed = {k: base(protocol)[k] for k in protocol.fine_steps}
    centre = {**fixed, **best}
    out, seen = [], [{**fixed, **p} for p in protocol.coarse]
    for key, step in protocol.fine_steps.items():
        for sign in (-1, 1):
            point = {**centre, key: round(centre[key] + sign * step, 6)}
            if in_range(protocol, key, point[key]) and point not in seen and point not in out:
                out.append(point)
    return out
