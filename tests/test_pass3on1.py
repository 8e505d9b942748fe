"""Scripted situations of the 3-on-1 game with known outcomes, and its options."""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest

from envs import pass3on1_v0
from envs.pass3on1 import LEFT, PASSER, RIGHT


def aim_at(env, target: int) -> int:
    """Macro policy: orbit the ball until the passer is behind it on the line to `target`, then kick."""
    w = env.world
    bx, by = w.ball_pos
    px, py = w.pos[PASSER]
    tx, ty = w.pos[target]
    want = math.atan2(by - ty, bx - tx)
    have = math.atan2(py - by, px - bx)
    err = (want - have + math.pi) % (2 * math.pi) - math.pi
    if abs(err) < 0.25:
        return 2
    return 0 if err > 0 else 1


def outcomes(interceptor: str, target: int, seeds=range(12)) -> collections.Counter:
    env = pass3on1_v0.parallel_env(passer_actions="macro", interceptor=interceptor)
    counts = collections.Counter()
    for seed in seeds:
        env.reset(seed=seed)
        while env.agents:
            _, rew, _, _, info = env.step({"passer_0": aim_at(env, target), "interceptor_0": 0})
        counts[info["passer_0"]["outcome"]] += 1
        assert rew["passer_0"] == {"success": 1.0, "failure": -1.0, "draw": 0.0}[info["passer_0"]["outcome"]]
        assert rew["interceptor_0"] == -rew["passer_0"]
    return counts


@pytest.mark.parametrize("side", ["right", "left"])
def test_interceptor_intercepts_a_pass_to_the_side_it_blocks(side):
    counts = outcomes(side, RIGHT if side == "right" else LEFT)
    assert counts["failure"] >= 8 and counts["success"] <= 1, counts


@pytest.mark.parametrize("side", ["right", "left"])
def test_open_pass_to_the_unblocked_receiver_succeeds(side):
    counts = outcomes(side, LEFT if side == "right" else RIGHT)
    assert counts["success"] >= 8 and counts["failure"] <= 1, counts


def test_schedule_is_right_then_left_then_random():
    env = pass3on1_v0.parallel_env(interceptor="schedule", schedule_stage=5)
    sides = []
    for k in range(40):
        _, info = env.reset(seed=k)
        sides.append(info["passer_0"]["side"])
        assert info["passer_0"]["trial"] == k
    assert sides[:5] == ["right"] * 5 and sides[5:10] == ["left"] * 5
    assert {"left", "right"} == set(sides[10:])
    _, info = env.reset(seed=0, options={"trial": 7})
    assert info["passer_0"]["side"] == "left"
    _, info = env.reset(seed=0, options={"side": "right", "trial": 7})
    assert info["passer_0"]["side"] == "right"


def test_primitive_actions_decode_to_robot_frame_velocities():
    env = pass3on1_v0.parallel_env(passer_actions="primitive", start_noise=0.0, interceptor="left")
    assert env.action_space("passer_0").n == 27 and env.action_space("interceptor_0").n == 1
    env.reset(seed=0)
    start = env.world.pos[PASSER].copy()
    heading = float(env.world.angle[PASSER])
    _, _, _, _, info = env.step({"passer_0": 13, "interceptor_0": 0})  # (0, 0, 0)
    assert info["passer_0"]["frames"] == 3
    assert np.hypot(*(env.world.pos[PASSER] - start)) < 1e-6
    for _ in range(5):
        env.step({"passer_0": 1 * 9 + 2 * 3 + 1, "interceptor_0": 0})  # (0, +v, 0): sideways to the left
    moved = env.world.pos[PASSER] - start
    left = np.array([-math.sin(heading), math.cos(heading)])
    assert moved @ left > 0.2 and abs(moved @ np.array([math.cos(heading), math.sin(heading)])) < 0.05


def test_learning_interceptor_has_two_macro_actions_and_blocks_accordingly():
    env = pass3on1_v0.parallel_env(passer_actions="macro", interceptor="learning", start_noise=0.0)
    assert env.action_space("interceptor_0").n == 2 and env.action_space("passer_0").n == 3
    env.reset(seed=0)
    for _ in range(6):  # the passer orbits; the interceptor blocks the left pass way
        obs, _, _, _, info = env.step({"passer_0": 0, "interceptor_0": 0})
        assert info["passer_0"]["frames"] == 10
    assert env.world.pos[1, 1] > 0.5  # moved to the left receiver's side (+y)
    assert obs["passer_0"].shape == (15,) and obs["interceptor_0"].shape == (17,)


def test_kick_ends_the_decisions_and_counts_a_pass():
    env = pass3on1_v0.parallel_env(passer_actions="macro", interceptor="right")
    env.reset(seed=3)
    steps = 0
    while env.agents:
        _, _, term, trunc, info = env.step({"passer_0": aim_at(env, LEFT), "interceptor_0": 0})
        steps += 1
    assert info["passer_0"]["passes"] == 1 and term["passer_0"] and not trunc["passer_0"]
    assert info["passer_0"]["frames"] > 10  # the last step ran until the pass was decided


def test_time_out_is_a_truncated_draw():
    env = pass3on1_v0.parallel_env(passer_actions="primitive", max_time=1.0, interceptor="left")
    env.reset(seed=0)
    while env.agents:
        _, rew, term, trunc, info = env.step({"passer_0": 4, "interceptor_0": 0})  # back off: never kicks
    assert info["passer_0"]["outcome"] == "draw" and trunc["passer_0"] and not term["passer_0"]
    assert rew["passer_0"] == 0.0


def test_ill_typed_and_invalid_options_are_rejected():
    with pytest.raises(ValueError, match="passer_actions"):
        pass3on1_v0.parallel_env(passer_actions="joystick")
    with pytest.raises(ValueError, match="max_time"):
        pass3on1_v0.parallel_env(max_time="long")
    with pytest.raises(ValueError, match="action_repeat"):
        pass3on1_v0.parallel_env(action_repeat=0)


def test_sensor_noise_changes_observations_but_not_physics():
    clean = pass3on1_v0.parallel_env(start_noise=0.0)
    noisy = pass3on1_v0.parallel_env(start_noise=0.0, noise_bearing=0.05, noise_distance=0.05, noise_image=0.02)
    oc, _ = clean.reset(seed=4)
    on, _ = noisy.reset(seed=4)
    assert not np.allclose(oc["passer_0"], on["passer_0"])
    np.testing.assert_allclose(oc["passer_0"], on["passer_0"], atol=0.6)


def test_observation_names_match_the_documented_layout():
    from envs.pass3on1 import OBS_NAMES

    env = pass3on1_v0.parallel_env(start_noise=0.0, start_heading_noise=0.0)
    obs, _ = env.reset(seed=0)
    for agent, names in OBS_NAMES.items():
        assert env.observation_space(agent).shape == (len(names),) == obs[agent].shape
    p = dict(zip(OBS_NAMES["passer_0"], obs["passer_0"]))
    # At the start the ball is straight ahead, 1.2 m away: image centre column, row set by the pinhole.
    cam = env.sensors.normal_camera
    v = (cam.pitch - math.atan2(cam.height, 1.2)) / (cam.vfov / 2)
    assert p["ball_visible"] == 1.0 and abs(p["ball_u"]) < 1e-6 and p["ball_v"] == pytest.approx(v, abs=0.01)
    assert p["ball_distance"] == pytest.approx(1.2, abs=0.01) and abs(p["ball_bearing"]) < 1e-6
    assert p["left_bearing"] > 0 > p["right_bearing"]  # left receiver counter-clockwise of the heading
    i = dict(zip(OBS_NAMES["interceptor_0"], obs["interceptor_0"]))
    assert i["passer_distance"] == pytest.approx(3.0, abs=0.01) and i["passer_visible"] == 1.0
