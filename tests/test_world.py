"""Physics sanity of the MSL world: rolling ball, robot limits, kicker, ball handling, goals, ball out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envs.world import BALL_FREE, BALL_HOLD, BALL_KICK, PhysicsParams, World


def test_kicked_ball_slows_and_stops_where_rolling_friction_says():
    params = PhysicsParams(kick_speed=2.0)
    w = World(1, params=params)
    w.reset(np.array([[-6.0, 0.0, 0.0]]), (-5.5, 0.0))
    cmd = [[0.3, 0.0, 0.0]]
    speeds = []
    for _ in range(600):
        w.step(cmd, [BALL_KICK])
        if w.kicked_by == 0:
            cmd = [[-0.5, 0.0, 0.0]]  # back off after the kick
        speeds.append(math.hypot(*w.ball_vel))
    kick_frame = next(i for i, s in enumerate(speeds) if s > 1.5)
    after = speeds[kick_frame:]
    assert after[0] == pytest.approx(2.0 + 0.3, abs=0.35)  # kick speed plus the robot's own forward speed
    assert all(b <= a + 1e-9 for a, b in zip(after, after[1:]))  # rolls slower and slower
    assert after[-1] == 0.0
    travelled = w.ball_pos[0] - (-5.5)
    expected = after[0] ** 2 / (2 * params.ball_rolling_decel)
    assert travelled == pytest.approx(expected, rel=0.15)


def test_robots_respect_speed_turn_and_acceleration_limits():
    p = PhysicsParams()
    w = World(3, params=p)
    w.reset(np.array([[-4.0, 0.0, 0.0], [0.0, 3.0, 1.0], [3.0, -3.0, -2.0]]), (6.0, 5.0))
    rng = np.random.default_rng(0)
    prev = w.vel[:3].copy()
    for _ in range(300):
        cmd = rng.uniform(-10, 10, size=(3, 3))
        w.step(cmd.tolist(), [BALL_FREE] * 3)
        speed = np.hypot(w.vel[:3, 0], w.vel[:3, 1])
        assert (speed <= p.max_speed * 1.02 + 1e-6).all()
        assert (np.abs(w.spin[:3]) <= p.max_turn + 1e-6).all()
        dv = np.hypot(*(w.vel[:3] - prev).T)
        assert (dv <= p.max_accel * p.frame_dt * 1.05 + 0.02).all()  # collisions may add a little
        prev = w.vel[:3].copy()


def test_each_robot_keeps_its_own_top_speed():
    w = World(3, max_speeds=(1.0, 2.0, 3.0))
    w.reset(np.array([[-6.0, -4.0, 0.0], [-6.0, 0.0, 0.0], [-6.0, 4.0, 0.0]]), (6.0, 5.0))
    top = np.zeros(3)
    for _ in range(90):  # full speed ahead for 3 s, in parallel lanes
        w.step([[10.0, 0.0, 0.0]] * 3, [BALL_FREE] * 3)
        top = np.maximum(top, np.hypot(w.vel[:3, 0], w.vel[:3, 1]))
    np.testing.assert_allclose(top, [1.0, 2.0, 3.0], rtol=0.02)
    for bad in ((1.0, 2.0), (1.0, 0.0, 2.0)):
        with pytest.raises(ValueError, match="max_speeds"):
            World(3, max_speeds=bad)


def test_commands_are_in_the_robot_frame():
    w = World(1)
    w.reset(np.array([[0.0, 0.0, math.pi / 2]]), (5.0, 5.0))  # facing +y
    for _ in range(60):
        w.step([[1.0, 0.0, 0.0]], [BALL_FREE])  # "forward"
    assert w.pos[0, 1] > 1.0 and abs(w.pos[0, 0]) < 0.05


def test_free_ball_bounces_held_ball_follows():
    w = World(1)
    w.reset(np.array([[0.0, 0.0, 0.0]]), (0.45, 0.0))
    for _ in range(30):
        w.step([[1.0, 0.0, 0.0]], [BALL_HOLD])
    # Held in front of the robot while it drives.
    offset = w.ball_pos - w.pos[0]
    assert np.hypot(*offset) == pytest.approx(w.params.robot_radius + w.params.ball_radius + 0.01, abs=0.02)
    assert w.kicked_by == -1 and w.last_touch == 0


def test_goal_and_ball_out_are_detected():
    w = World(1)
    w.reset(np.array([[-8.0, -5.0, 0.0]]), (7.0, 0.3), ball_vel=(4.0, 0.0))
    for _ in range(120):
        w.step([[0.0, 0.0, 0.0]], [BALL_FREE])
        if w.ball_goal():
            break
    assert w.ball_goal() == 1 and not w.ball_out()
    w.reset(np.array([[-8.0, -5.0, 0.0]]), (-3.0, 5.0), ball_vel=(0.0, 3.0))
    for _ in range(60):
        w.step([[0.0, 0.0, 0.0]], [BALL_FREE])
    assert w.ball_out() and w.ball_goal() == 0
    # The goal frame stops a shot: the ball never passes the back of the net.
    w.reset(np.array([[-8.0, -5.0, 0.0]]), (-7.0, 0.0), ball_vel=(-6.0, 0.0))
    seen = set()
    for _ in range(120):
        w.step([[0.0, 0.0, 0.0]], [BALL_FREE])
        assert w.ball_pos[0] > -(9.0 + 0.6)
        seen.add(w.ball_goal())
    assert -1 in seen and 1 not in seen


def test_reset_rebuilds_the_space_deterministically():
    w = World(2)
    poses = np.array([[-1.0, 0.0, 0.0], [1.0, 0.2, math.pi]])
    runs = []
    for _ in range(2):
        w.reset(poses, (0.0, 0.0))
        for k in range(200):
            w.step([[1.0, 0.0, 0.3], [1.0, 0.1, -0.2]], [BALL_KICK, BALL_FREE])
        runs.append(w.state_vector().copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_reset_while_the_ball_is_in_a_kick_region_reports_no_callback_errors(monkeypatch):
    import gc
    import sys

    errors = []
    monkeypatch.setattr(sys, "unraisablehook", lambda info: errors.append(info))
    w = World(2)
    for k in range(5):
        w.reset(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, math.pi]]), (0.40, 0.0))
        for _ in range(5):
            w.step([[0.0, 0.0, 0.0]] * 2, [BALL_HOLD, BALL_FREE])
        assert 0 in w.in_region
        gc.collect()
    w.reset(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, math.pi]]), (-3.0, 0.0))
    gc.collect()
    w.step([[0.0, 0.0, 0.0]] * 2, [BALL_HOLD, BALL_FREE])
    assert errors == [] and w.in_region == set()
