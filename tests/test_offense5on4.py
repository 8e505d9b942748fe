"""The 5-on-4 game (paper §4.1): API, determinism, reachable outcomes, scripted situations, rules."""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from envs import offense5on4_v0, offense5on4_v1
from envs.offense5on4 import DEF, OBS_NAMES, OFF
from envs.render import CYAN, MAGENTA

REACH = 0.25 + 0.11 + 0.01  # robot radius + ball radius + gap: where a held ball sits
FAR_DEFENCE = [(7.0, 5.0, math.pi), (7.0, -5.0, math.pi), (5.0, 5.5, math.pi), (5.0, -5.5, math.pi)]
MATES = [(-1.0, 3.0, math.pi), (-6.0, 4.0, 0.0), (-6.0, -4.0, 0.0), (-1.0, -3.0, math.pi)]


def scene(passer=(-4.0, 0.0, 0.0), mates=MATES, defence=FAR_DEFENCE) -> dict:
    """A `reset(options={"scene": ...})` scene with the ball held by offense_0 at `passer`."""
    x, y, th = passer
    return {"offense": [passer, *mates], "defense": list(defence),
            "ball": (x + REACH * math.cos(th), y + REACH * math.sin(th))}


def act(env, passer_action: int, others: int = 0) -> dict:
    """Actions for all live agents: `passer_action` for the decider, `others` for the other attackers."""
    return {a: passer_action if a == deciding(env) else others if a.startswith("offense") else 0 for a in env.agents}


def deciding(env) -> str:
    return f"offense_{env.passer}"


def random_rollout(env, seed: int, steps: int):
    rng = np.random.default_rng(seed)
    trace = []
    obs, info = env.reset(seed=seed)
    episode = 0
    for _ in range(steps):
        if not env.agents:
            episode += 1
            obs, info = env.reset(seed=seed + 1000 * episode)
        obs, rew, term, trunc, info = env.step({a: int(rng.integers(env.action_space(a).n)) for a in env.agents})
        trace.append((np.concatenate([obs[a] for a in sorted(obs)]), tuple(rew[a] for a in sorted(rew)),
                      tuple((info[a]["passer"], info[a]["passes"], info[a]["event"], info[a]["frames"],
                             info[a].get("outcome")) for a in sorted(info))))
    return trace


# ----------------------------------------------------------------------------------- API
def test_parallel_api():
    parallel_api_test(offense5on4_v0.parallel_env(), num_cycles=300)


def test_agents_spaces_and_observation_names():
    env = offense5on4_v0.parallel_env()
    assert env.possible_agents == [f"offense_{i}" for i in range(5)] + [f"defense_{j}" for j in range(4)]
    for a in env.possible_agents:
        team = "offense" if a.startswith("offense") else "defense"
        assert env.action_space(a).n == (5 if team == "offense" else 1)
        assert env.observation_space(a).shape == (len(OBS_NAMES[a]),) and env.observation_names(a) == OBS_NAMES[a]
        assert OBS_NAMES[a][0] == ("is_passer" if team == "offense" else "is_interceptor")
    assert len(OBS_NAMES["offense_0"]) == 36 and len(OBS_NAMES["defense_3"]) == 31
    obs, info = env.reset(seed=4)
    passers = [a for a in env.agents if info[a]["passer"]]
    assert passers == [deciding(env)]  # exactly one decider: the attacker nearest to the ball
    s = env.world.s
    bx, by = s[9][1], s[9][2]
    dist = [math.hypot(s[i][1] - bx, s[i][2] - by) for i in OFF]
    assert env.passer == int(np.argmin(dist))
    for a in env.agents:
        assert obs[a].dtype == np.float32 and env.observation_space(a).contains(obs[a])
        flag = obs[a][0]
        if a.startswith("offense"):
            assert flag == (1.0 if info[a]["passer"] else 0.0)
        else:
            assert flag == (1.0 if info[a]["role"] == "intercept" else 0.0)
    assert sum(info[a]["role"] == "intercept" for a in env.agents if a.startswith("defense")) == 1
    assert obs["offense_0"][OBS_NAMES["offense_0"].index("time_left")] == pytest.approx(30.0)


def test_out_of_space_action_raises():
    env = offense5on4_v0.parallel_env()
    env.reset(seed=0)
    for agent, bad in (("offense_3", 5), ("offense_0", -1), ("defense_1", 1), ("offense_2", 1.5)):
        with pytest.raises(ValueError, match=agent):
            env.step({**{a: 0 for a in env.agents}, agent: bad})
    with pytest.raises(ValueError, match="defense_2"):
        env.step({a: 0 for a in env.agents if a != "defense_2"})


@pytest.mark.parametrize("options, name", [({"no_such_option": 1}, "no_such_option"),
                                           ({"max_time": "long"}, "max_time"),
                                           ({"receiver_order": "alphabetical"}, "receiver_order"),
                                           ({"script_period": 0}, "script_period")])
def test_bad_options_raise_naming_them(options, name):
    with pytest.raises(ValueError, match=name):
        offense5on4_v0.parallel_env(**options)


def test_render_draws_both_teams():
    env = offense5on4_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=2)
    env.step({a: 0 for a in env.agents})
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    pixels = frame.reshape(-1, 3)
    for colour in (MAGENTA, CYAN):
        assert (pixels == colour).all(axis=1).sum() > 100, colour
    assert "passes" in env._caption() and "trial 0" in env._caption()
    env.close()


def test_state_is_the_world_state():
    env = offense5on4_v0.parallel_env()
    env.reset(seed=3)
    np.testing.assert_array_equal(env.state(), env.world.state_vector())
    assert env.state().shape == (6 * 9 + 4,)


# --------------------------------------------------------------------------- determinism
def test_same_seed_same_game_over_500_steps_and_seeds_differ():
    make = lambda: offense5on4_v0.parallel_env(noise_bearing=0.02, noise_distance=0.02)  # noqa: E731
    a, b = random_rollout(make(), 11, 500), random_rollout(make(), 11, 500)
    assert len(a) == len(b) == 500
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb and ia == ib
    assert sum(1 for _, _, info in a if info[0][4] is not None) >= 20  # many episodes, not one long one
    c = random_rollout(make(), 12, 500)
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(a, c))


def test_only_the_passers_action_matters():
    env = offense5on4_v0.parallel_env()
    runs = []
    for others in (0, 3):
        env.reset(seed=5)
        trace = []
        for k in range(4):
            if not env.agents:
                break
            obs, rew, *_ = env.step(act(env, k % 5, others))
            trace.append((obs["offense_0"].copy(), rew["offense_0"]))
        runs.append(trace)
    assert len(runs[0]) == len(runs[1])
    for (oa, ra), (ob, rb) in zip(*runs):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb


# ------------------------------------------------------------------------------ outcomes
def test_every_outcome_is_reachable_with_random_actions_and_rewards_follow_it():
    env = offense5on4_v0.parallel_env()
    rng = np.random.default_rng(0)
    outcomes = collections.Counter()
    for seed in range(150):
        env.reset(seed=seed)
        while env.agents:
            _, rew, term, trunc, info = env.step({a: int(rng.integers(env.action_space(a).n)) for a in env.agents})
            r, i = rew["offense_0"], info["offense_0"]
            assert all(rew[d] == -r for d in env.possible_agents if d.startswith("defense"))
            if "outcome" in i:
                assert r == {"success": 10.0, "failure": -1.0, "draw": 0.0}[i["outcome"]]
                assert term["offense_0"] != trunc["offense_0"]
                assert trunc["offense_0"] == (i["event"] == "timeout")
            else:
                assert r in (0.0, 0.05, 0.1) and i["frames"] >= 1
        outcomes[info["offense_0"]["outcome"]] += 1
        if len(outcomes) == 3 and seed >= 50:
            break
    assert set(outcomes) == {"success", "failure", "draw"}, outcomes
    assert outcomes["failure"] > outcomes["success"]  # random play mostly loses the ball (paper: 97 %)


def test_time_out_is_a_truncated_draw():
    env = offense5on4_v0.parallel_env(max_time=1.0)
    env.reset(seed=0, options={"scene": scene(passer=(-4.0, 0.0, math.pi))})
    steps = 0
    while env.agents:
        _, rew, term, trunc, info = env.step(act(env, 4))
        steps += 1
    assert info["offense_0"]["outcome"] == "draw" and info["offense_0"]["event"] == "timeout"
    assert trunc["offense_0"] and not term["offense_0"] and rew["offense_0"] == 0.0
    assert env.world.frame == 30


# ----------------------------------------------------------------------- scripted scenes
@pytest.mark.parametrize("receiver", ["offense_1", "offense_4"])
def test_open_pass_to_an_unmarked_receiver_is_received_and_makes_it_the_passer(receiver):
    env = offense5on4_v0.parallel_env()
    _, info = env.reset(seed=0, options={"scene": scene()})
    order = info["offense_0"]["receivers"]
    assert order == ["offense_3", "offense_4", "offense_1", "offense_2"]  # clockwise-most (rightmost) first
    _, rew, term, trunc, info = env.step(act(env, order.index(receiver)))
    assert info["offense_0"]["event"] == "received" and info["offense_0"]["passes"] == 1
    assert "outcome" not in info["offense_0"] and not term["offense_0"] and not trunc["offense_0"]
    assert rew["offense_0"] == pytest.approx(0.1)
    assert [a for a in env.agents if info[a]["passer"]] == [receiver]
    assert 5 < info[receiver]["frames"] < 90
    k = int(receiver[-1])
    assert env.world.last_touch == k and math.hypot(*(env.world.ball_pos - env.world.pos[k])) < 0.45


def test_pass_into_a_defender_is_an_interception():
    defence = [(-2.0, 0.0, math.pi)] + FAR_DEFENCE[1:]
    env = offense5on4_v0.parallel_env()
    _, info = env.reset(seed=0, options={"scene": scene(mates=[(1.0, 0.0, math.pi)] + MATES[1:], defence=defence)})
    _, rew, term, _, info = env.step(act(env, info["offense_0"]["receivers"].index("offense_1")))
    assert info["offense_0"]["outcome"] == "failure" and info["offense_0"]["event"] == "interception"
    assert rew["offense_0"] == -1.0 and rew["defense_0"] == 1.0 and term["offense_0"]


def test_shot_at_an_open_goal_scores_ten():
    for seed in range(4):  # shot noise differs with the seed
        env = offense5on4_v0.parallel_env()
        env.reset(seed=seed, options={"scene": scene(passer=(6.3, 0.5, 0.0))})
        _, rew, term, _, info = env.step(act(env, 4))
        assert info["offense_0"]["outcome"] == "success" and info["offense_0"]["event"] == "goal"
        assert rew["offense_0"] == 10.0 and rew["defense_3"] == -10.0 and term["offense_0"]
        assert env.world.ball_goal() == 1
    env = offense5on4_v0.parallel_env(reward_goal=3.0, defense_reward="zero")
    env.reset(seed=0, options={"scene": scene(passer=(6.3, 0.5, 0.0))})
    _, rew, *_ = env.step(act(env, 4))
    assert rew["offense_2"] == 3.0 and rew["defense_0"] == 0.0


def test_shot_at_a_blocked_goal_does_not_score():
    wall = [(8.6, y, math.pi) for y in (-0.75, -0.25, 0.25, 0.75)]  # four defenders in the goal mouth
    for seed in range(4):
        env = offense5on4_v0.parallel_env(penalty_ban_time=0.0)
        env.reset(seed=seed, options={"scene": scene(passer=(6.3, 0.0, 0.0), defence=wall)})
        _, rew, _, _, info = env.step(act(env, 4))
        assert info["offense_0"]["outcome"] == "failure", info["offense_0"]
        assert rew["offense_0"] == -1.0 and env.world.ball_goal() == 0


def test_dribble_far_from_goal_ends_the_decision_at_the_time_cap():
    env = offense5on4_v0.parallel_env(decision_time=2.0)
    start = scene(passer=(-8.0, 0.0, 0.0))
    start["defense"] = [(8.0, 5.0, 0.0), (8.0, -5.0, 0.0), (7.0, 5.5, 0.0), (6.0, -5.5, 0.0)]
    env.reset(seed=0, options={"scene": start})
    x0 = float(env.world.pos[0, 0])
    _, rew, _, _, info = env.step(act(env, 4))
    assert info["offense_0"]["event"] == "time_cap" and info["offense_0"]["frames"] == 60
    assert rew["offense_0"] == pytest.approx(0.05) and info["offense_0"]["passer"]
    assert float(env.world.pos[0, 0]) > x0 + 1.0  # it carried the ball toward the goal
    assert math.hypot(*(env.world.ball_pos - env.world.pos[0])) < 0.45


def test_receivers_take_the_corners_of_a_rectangle_and_face_the_ball():
    env = offense5on4_v0.parallel_env(decision_time=2.0)
    env.reset(seed=0, options={"scene": scene()})
    bx, by = env.world.ball_pos
    slots = [env._slot[i] for i in OFF if i != env.passer]
    xs, ys = sorted({round(x, 9) for x, _ in slots}), sorted({round(y, 9) for _, y in slots})
    assert len(set(slots)) == 4 and len(xs) == 2 and len(ys) == 2  # four distinct corners
    assert xs[1] - xs[0] == pytest.approx(5.0) and ys[1] - ys[0] == pytest.approx(6.0)
    assert (xs[0] + xs[1]) / 2 == pytest.approx(bx + 1.0) and (ys[0] + ys[1]) / 2 == pytest.approx(by)
    before = [math.hypot(*(env.world.pos[i] - env._slot[i])) for i in OFF if i != 0]
    _, _, _, _, info = env.step(act(env, 4))  # the passer dribbles; the decision ends at the cap
    assert info["offense_0"]["event"] == "time_cap"
    w = env.world
    for k, i in enumerate(i for i in OFF if i != 0):
        to_ball = math.atan2(w.ball_pos[1] - w.pos[i, 1], w.ball_pos[0] - w.pos[i, 0])
        assert abs(math.remainder(to_ball - w.angle[i], 2 * math.pi)) < 0.3  # gazing at the ball
        assert math.hypot(*(w.pos[i] - env._slot[i])) < before[k]  # closing in on its (moving) corner


def test_pass_and_go_runs_toward_the_goal():
    env = offense5on4_v0.parallel_env()
    env.reset(seed=0, options={"scene": scene()})
    x0 = float(env.world.pos[0, 0])
    _, _, _, _, info = env.step(act(env, info_index(env, "offense_1")))
    assert info["offense_0"]["event"] == "received"
    kicked_at = env.world.frame - info["offense_0"]["frames"]
    assert env._go_until[0] > env.world.frame > kicked_at  # still running: 2 s after the kick
    assert float(env.world.pos[0, 0]) > x0 + 0.5 and env.world.vel[0, 0] > 1.0


def info_index(env, receiver: str) -> int:
    """The pass action to `receiver` for the current passer (receiver order of its infos)."""
    return env._info(deciding(env))["receivers"].index(receiver)


def test_receiver_order_by_distance():
    env = offense5on4_v0.parallel_env(receiver_order="distance")
    mates = [(-1.0, 3.5, 0.0), (-6.0, 4.0, 0.0), (-7.0, -4.0, 0.0), (-1.5, -3.0, 0.0)]
    _, info = env.reset(seed=0, options={"scene": scene(mates=mates)})
    assert info["offense_0"]["receivers"] == ["offense_4", "offense_2", "offense_1", "offense_3"]


@pytest.mark.parametrize("ban, allowed", [(30.0, False), (0.0, True)])
def test_defenders_keep_out_of_the_penalty_area_during_the_ban(ban, allowed):
    # The passer holds the ball inside the penalty area, turned away from the goal; the nearest
    # defender would go for the ball, unless it may not enter the area.
    start = scene(passer=(8.0, 2.0, math.pi), defence=[(6.0, 2.0, 0.0), (3.0, 5.5, 0.0), (3.0, -5.5, 0.0),
                                                        (0.5, -3.0, 0.0)])
    env = offense5on4_v0.parallel_env(penalty_ban_time=ban)
    env.reset(seed=0, options={"scene": start})
    field, w = env.world.field, env.world
    deepest = []
    advance = w.advance  # every frame's physics (the game computes the velocities itself)

    def watched(modes):
        advance(modes)
        deepest.append(max(w.s[d][1] for d in DEF))

    w.advance = watched
    env.step(act(env, 4))
    front = field.half_length - field.penalty_depth  # 6.75
    if allowed:
        assert max(deepest) > front + 0.3
    else:
        assert max(deepest) < front - 0.2


def test_reset_scene_is_validated():
    env = offense5on4_v0.parallel_env()
    with pytest.raises(ValueError, match="scene"):
        env.reset(seed=0, options={"scene": {"offense": [(0, 0, 0)] * 4, "defense": [(1, 1, 0)] * 4, "ball": (0, 0)}})
    _, info = env.reset(seed=0, options={"trial": 41, "whatever": 1})
    assert info["offense_0"]["trial"] == 41
    _, info = env.reset(seed=0)
    assert info["offense_0"]["trial"] == 42


def test_random_start_positions_follow_the_rules():
    env = offense5on4_v0.parallel_env()
    field = env.world.field
    for seed in range(20):
        env.reset(seed=seed)
        pos = env.world.pos
        assert (pos[list(OFF), 0] < -0.5).all() and (pos[list(DEF), 0] > 0.5).all()
        for d in DEF:
            assert math.hypot(*pos[d]) > field.centre_radius and not field.in_penalty_area(*pos[d], 1)
        gaps = [math.hypot(*(pos[i] - pos[j])) for i in range(9) for j in range(i)]
        assert min(gaps) >= 1.0
        assert math.hypot(*(env.world.ball_pos - pos[env.passer])) == pytest.approx(REACH)


def test_compiled_hypot_is_cpythons_bit_for_bit():
    from envs.kernels import py_hypot
    rng = np.random.default_rng(0)
    for scale in (1e-3, 1.0, 30.0):
        for x, y in rng.normal(0.0, scale, (4000, 2)).tolist():
            assert py_hypot(x, y) == math.hypot(x, y)
    for x, y in [(0.0, 0.0), (-0.0, 3.0), (3.0, 4.0), (5e-324, 1e-320), (1e308, 1e308), (math.inf, 1.0)]:
        assert py_hypot(x, y) == math.hypot(x, y)


def test_compiled_open_goal_gap_equals_the_python_one_bit_for_bit():
    from envs.field import FieldSpec
    from envs.formation import open_goal_gap
    from envs.kernels_offense import open_goal_gap as compiled
    rng = np.random.default_rng(2)
    f = FieldSpec()
    state = np.zeros(6 * 10)
    for _ in range(2000):
        xy = np.column_stack((rng.uniform(-9.5, 9.5, 9), rng.uniform(-6.5, 6.5, 9)))
        if rng.random() < 0.2:  # robots right on a shot line, and one at a post
            xy[1] = xy[0] + rng.uniform(0.0, 1.0) * (np.array([9.0, rng.uniform(-0.75, 0.75)]) - xy[0])
            xy[2] = (9.0, 0.75)
        state[1:54:6], state[2:54:6] = xy[:, 0], xy[:, 1]
        i = int(rng.integers(5))
        others = [tuple(xy[j]) for j in range(9) if j != i]
        assert compiled(state, i, f.half_length, f.goal_width / 2.0) == open_goal_gap(f, *xy[i], others)


# v1 away from v0's values, on the clear-line rule: the kernels' constants and branches v0 leaves unused.
V1_OPTIONS = {"offense_speed": 2.2, "defense_speed": 1.2, "dribble_speed_ratio": 0.7, "kick_speed": 6.5,
              "mark_gap": 1.4, "shot_rule": "clear_line", "shot_range": None, "clear_line_gap": 0.5}
VERSIONS = pytest.mark.parametrize("make", [offense5on4_v0.parallel_env,
                                            lambda: offense5on4_v1.parallel_env(**V1_OPTIONS)], ids=["v0", "v1"])


@VERSIONS
def test_compiled_observations_equal_the_python_ones_bit_for_bit(make):
    env = make()
    rng = np.random.default_rng(3)
    env.reset(seed=3)
    for _ in range(60):
        if not env.agents:
            env.reset(seed=int(rng.integers(1000)))
        compiled = env._observe_all()
        for a in env.agents:
            assert compiled[a].dtype == np.float32 and compiled[a].tobytes() == env._observe(a).tobytes()
        env.step({a: int(rng.integers(env.action_space(a).n)) for a in env.agents})


@VERSIONS
def test_fused_frame_kernel_equals_the_separate_kernels_bit_for_bit(make):
    """`kernels_offense.offense_frame` = passer_command, offense_commands and World.step's
    body_velocities called one by one, as the frame loop called them before they were fused."""
    from envs import kernels as kn, kernels_offense as kof
    env = make()
    control, checked, shots = env._control, [0], [0]

    def checked_control():
        w, P = env.world, env.passer
        cmd, modes, vel = env._cmd.copy(), env._modes.copy(), w._cmd.copy()
        region, touch, shooting = P in w.in_region, w.last_touch == P, env.shooting
        control()
        shots[0] += env.shooting and not shooting
        _, bx, by, bvx, bvy, bw = w.s[9]
        if P >= 0:
            if env.action < 4:
                args = (0, env._receiver, 0.0, 0.0, False, False)
            elif not env.shooting:
                args = (1, -1, w.field.half_length, 0.0, region, touch)
            else:
                args = (2, -1, *env._aim, False, False)
            kind, r, tx, ty, reg, tch = args
            modes[P] = kof.passer_command(w._flat, cmd, env._k, P, kind, r, tx, ty, bx, by, reg, tch, 2.0)
            assert modes[P] >= 0
        passing = env.kicker >= 0 and not env.shot
        kof.offense_commands(w._flat, cmd, modes, env._slot_xy, env._go_until, env._marks, env._k, P,
                             env._receiver if passing else -1, 2 if passing else 0, w.frame,
                             w.frame < env._ban_frames, env.interceptor, *env._icpt, bx, by, bvx, bvy)
        kn.body_velocities(w._flat, cmd, vel, w._limits, bvx, bvy, bw)
        assert cmd.tobytes() == env._cmd.tobytes() and modes.tobytes() == env._modes.tobytes()
        assert vel.tobytes() == w._cmd.tobytes()
        checked[0] += 1

    env._control = checked_control
    rng = np.random.default_rng(5)
    env.reset(seed=5)
    for _ in range(400):
        if not env.agents:
            env.reset(seed=int(rng.integers(1000)))
        env.step({a: int(rng.integers(env.action_space(a).n)) for a in env.agents})
    assert checked[0] > 5000 and shots[0] > 0
