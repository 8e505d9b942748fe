"""Version 1 of the games: every calibratable option is documented, validated against its physical range
and consumed; some of them measured in play. (v1 at v0's values plays as v0: tests/test_golden.py.)"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

import envs
from envs.options import free_options, range_text

_spec = importlib.util.spec_from_file_location("golden_record", Path(__file__).parent / "golden" / "record.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)

V1 = {family: envs.make(f"{family}_v1").Options for family in ("pass3on1", "offense5on4")}
V0 = {family: envs.make(f"{family}_v0").Options for family in V1}
FREE = [(family, name) for family, cls in V1.items() for name in free_options(cls)]
# Option sets whose random play reaches every parameter often: kicks, interceptions, shots.
PLAY = {"pass3on1": {"passer_actions": "macro", "interceptor": "learning"},
        "offense5on4": {"defense_speed": 1.0}}  # slower defenders let more dribbles come near the goal
REACH = 0.25 + 0.11 + 0.01  # robot radius + ball radius + gap: where a held ball sits


def applicable(family: str, name: str) -> dict:
    """Options under which `name` applies: the 5-on-4 shot rule it belongs to, if any."""
    if family == "pass3on1":
        return {}
    return next({"shot_rule": rule} for rule in ("range", "clear_line")
                if name not in V1[family](shot_rule=rule).inapplicable())


def test_the_calibratable_options_cover_the_simulators_free_parameters():
    assert set(free_options(V1["pass3on1"])) == {
        "passer_speed", "interceptor_speed", "receiver_speed", "kick_speed", "block_fraction"}
    assert set(free_options(V1["offense5on4"])) == {
        "offense_speed", "defense_speed", "dribble_speed_ratio", "kick_speed", "mark_gap", "shot_noise",
        "shoot_distance", "shot_range", "dribble_stop_distance", "clear_line_gap"}


def chosen(family: str) -> dict:
    """The point the committed calibration chose (docs/calibration/<game>/calibration.json)."""
    path = Path(__file__).resolve().parents[1] / "docs" / "calibration" / f"{family}_v1" / "calibration.json"
    return json.loads(path.read_text(encoding="utf-8"))["chosen"]


@pytest.mark.parametrize("family,name", FREE)
def test_each_option_is_documented_with_its_range_and_defaults_to_the_calibrated_value(family, name):
    doc = " ".join(importlib.import_module(envs.GAMES[f"{family}_v1"]).__doc__.split())
    field = free_options(V1[family])[name]
    assert f"`{name}`" in doc and range_text(field) in doc, (name, range_text(field))
    lo, hi = field.metadata["range"]
    assert field.default is None or lo <= field.default <= hi
    if name in chosen(family):
        assert field.default == chosen(family)[name]
    elif hasattr(V0[family], name):  # clear_line_gap belongs to a rule v0 does not have
        assert field.default == getattr(V0[family], name)
    if name not in {f.name for f in dataclasses.fields(V0[family])}:  # fixed in v0, not an option there
        with pytest.raises(ValueError, match=f"unknown option.*'{name}'"):
            envs.make(f"{family}_v0", **{name: field.default})


def test_the_calibrated_shot_rule_is_v1s_default():
    point = chosen("offense5on4")
    assert V1["offense5on4"]().shot_rule == point.get("shot_rule", V0["offense5on4"].shot_rule)


@pytest.mark.parametrize("family,name", FREE)
def test_each_option_outside_its_range_is_rejected_naming_it_and_the_range(family, name):
    field = free_options(V1[family])[name]
    lo, hi = field.metadata["range"]
    extra = applicable(family, name)
    for bad in (lo - 0.01 * (hi - lo), hi + 0.01 * (hi - lo), math.nan, math.inf):
        with pytest.raises(ValueError, match=rf"option '{name}'.*range \[{lo:g}, {hi:g}\]"):
            envs.make(f"{family}_v1", **extra, **{name: bad})
    with pytest.raises(ValueError, match=name):
        envs.make(f"{family}_v1", **extra, **{name: "fast"})
    for good in (lo, hi):
        env = envs.make(f"{family}_v1", **extra, **{name: good})
        env.reset(seed=0)
        env.step({a: 0 for a in env.agents})


@pytest.mark.parametrize("family,name", FREE)
def test_each_option_is_consumed(family, name):
    """The far end of its range changes what the game plays from the same seed and actions."""
    field = free_options(V1[family])[name]
    options = {**PLAY[family], **applicable(family, name)}
    value = options.get(name, field.default)
    lo, hi = field.metadata["range"]

    def play(**change):
        make = lambda **o: envs.make(f"{family}_v1", **o)  # noqa: E731
        return golden.trajectory(make, {**options, **change}, seed=1, steps=150)["sha256"]

    base = play()
    assert play(**{name: value}) == base
    far = lo if value - lo > hi - value else hi          # the end of the range farther from the value
    assert play(**{name: far}) != base, name
    if name == "shot_range":
        assert play(shot_range=None) != play(shot_range=lo)


def test_an_option_of_the_other_shot_rule_is_rejected_naming_it():
    with pytest.raises(ValueError, match="'clear_line_gap' applies only with shot_rule='clear_line'"):
        envs.make("offense5on4_v1", clear_line_gap=0.8)
    with pytest.raises(ValueError, match="'dribble_stop_distance' applies only with shot_rule='range'"):
        envs.make("offense5on4_v1", shot_rule="clear_line", dribble_stop_distance=1.0)
    with pytest.raises(ValueError, match="shot_rule"):
        envs.make("offense5on4_v1", shot_rule="whenever")


def test_speeds_and_kick_speed_reach_the_physics():
    env = envs.make("pass3on1_v1", passer_speed=1.2, interceptor_speed=2.5, receiver_speed=1.8, kick_speed=7.0)
    assert env.world.max_speeds == (1.2, 2.5, 1.8, 1.8) and env.world.params.kick_speed == 7.0
    env = envs.make("offense5on4_v1", offense_speed=2.0, defense_speed=1.1, kick_speed=3.5)
    assert env.world.max_speeds == (2.0,) * 5 + (1.1,) * 4 and env.world.params.kick_speed == 3.5


@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_the_passers_primitive_moves_are_clipped_to_its_top_speed(speed):
    env = envs.make("pass3on1_v1", passer_speed=speed, start_noise=0.0, interceptor="left")
    env.reset(seed=0)
    top = 0.0
    for _ in range(10):  # (-v, +v, 0): back and to the left, 0.8 * sqrt(2) = 1.13 m/s commanded
        obs, *_ = env.step({"passer_0": 0 * 9 + 2 * 3 + 1, "interceptor_0": 0})
        top = max(top, math.hypot(obs["passer_0"][11], obs["passer_0"][12]))
    assert top == pytest.approx(min(speed, 0.8 * math.sqrt(2)), rel=0.02)


@pytest.mark.parametrize("kick", [3.0, 7.5])
def test_a_kick_leaves_at_the_kick_speed(kick):
    env = envs.make("pass3on1_v1", passer_actions="macro", interceptor="left", kick_speed=kick)
    env.reset(seed=2)
    speeds = []
    env.world.on_frame = lambda: speeds.append(math.hypot(*env.world.ball_vel)) if env.world.kicked_by == 0 else None
    while env.agents and not speeds:
        env.step({"passer_0": 2, "interceptor_0": 0})
    assert speeds and kick <= speeds[0] <= kick + 1.5  # plus the kicker's own forward speed (up to 1.5 m/s)


@pytest.mark.parametrize("fraction", [0.2, 0.7])
def test_the_interceptor_blocks_at_its_fraction_of_the_pass_way(fraction):
    env = envs.make("pass3on1_v1", passer_actions="macro", interceptor="left", block_fraction=fraction)
    env.reset(seed=0)
    for _ in range(12):  # the passer orbits the ball for 4 s; the interceptor settles on the left pass way
        env.step({"passer_0": 0, "interceptor_0": 0})
    w = env.world
    target = w.ball_pos + fraction * (w.pos[2] - w.ball_pos)
    assert np.hypot(*(w.pos[1] - target)) < 0.1


def test_the_5on4_rules_read_their_options():
    from envs import kernels_offense as kof
    env = envs.make("offense5on4_v1", mark_gap=1.7, dribble_speed_ratio=0.6, shot_rule="clear_line",
                    clear_line_gap=0.9, shot_range=None)
    k = env._k
    assert (k[kof.K_GAP], k[kof.K_DRIBBLE], k[kof.K_SHOT_RULE], k[kof.K_CLEAR_GAP]) == (1.7, 0.6, 1.0, 0.9)
    assert k[kof.K_SHOT_RANGE] == math.inf


def _shot(env) -> tuple[int, float] | None:
    """Dribble-shoot for one decision: the frame at which it turned into a shot, if it did, and how near
    the nearest defender was then."""
    at = []

    def hook():
        if env.shooting and not at:
            s = env.world.s
            at.append((env.world.frame, min(math.hypot(s[d][1] - s[0][1], s[d][2] - s[0][2]) for d in range(5, 9))))
    env.world.on_frame = hook
    env.step({a: 4 if a == "offense_0" else 0 for a in env.agents})
    return at[0] if at else None


OPEN_SCENE = {"offense": [(-1.0, 0.0, 0.0), (-1.0, 3.0, math.pi), (-6.0, 4.0, 0.0), (-6.0, -4.0, 0.0),
                          (-1.0, -3.0, math.pi)],
              "defense": [(7.0, 5.0, math.pi), (7.0, -5.0, math.pi), (5.0, 5.5, math.pi), (5.0, -5.5, math.pi)],
              "ball": (-1.0 + REACH, 0.0)}


# The scenes below were laid out for v0's defenders: their speed, kick and marking gap at v0's values.
AT_V0 = {k: getattr(V0["offense5on4"], k) for k in ("defense_speed", "kick_speed", "mark_gap")}


def test_clear_line_rule_shoots_as_soon_as_the_line_is_clear_and_range_rule_when_pressed():
    env = envs.make("offense5on4_v1", shot_rule="clear_line", shot_range=None, **AT_V0)
    env.reset(seed=0, options={"scene": OPEN_SCENE})
    assert _shot(env)[0] == 1  # 10 m out, nobody near the shot lines: it shoots at once
    env = envs.make("offense5on4_v1", shot_rule="range", shot_range=None, **AT_V0)
    env.reset(seed=0, options={"scene": OPEN_SCENE})
    frame, nearest = _shot(env)  # it dribbles on until the interceptor presses it
    assert frame > 30 and nearest < 1.5


def test_clear_line_rule_waits_while_a_robot_stands_on_every_shot_line():
    keeper = [(8.0, 0.0, math.pi)]  # in front of the goal (no penalty-area ban), nearest to no one
    scene = {**OPEN_SCENE, "defense": keeper + OPEN_SCENE["defense"][1:]}
    waits = {}
    for gap in (0.4, 1.2):
        env = envs.make("offense5on4_v1", shot_rule="clear_line", shot_range=None, clear_line_gap=gap,
                        penalty_ban_time=0.0)
        env.reset(seed=0, options={"scene": scene})
        shot = _shot(env)
        waits[gap] = shot[0] if shot else math.inf
    assert waits[0.4] == 1 < 10 < waits[1.2]


@pytest.mark.parametrize("ratio", [0.5, 1.0])
def test_the_dribbler_runs_at_its_speed_ratio(ratio):
    env = envs.make("offense5on4_v1", offense_speed=2.0, dribble_speed_ratio=ratio, shot_range=None)
    env.reset(seed=0, options={"scene": {**OPEN_SCENE, "offense": [(-7.0, 0.0, 0.0)] + OPEN_SCENE["offense"][1:],
                                         "ball": (-7.0 + REACH, 0.0)}})
    top = []
    env.world.on_frame = lambda: top.append(math.hypot(*env.world.vel[0]))
    env.step({a: 4 if a == "offense_0" else 0 for a in env.agents})
    assert max(top) == pytest.approx(2.0 * ratio, rel=0.03)
