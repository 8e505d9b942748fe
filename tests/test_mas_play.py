"""mas.holding and mas.play: the play loop's compiled steps against the plain Python loop they replace.

The reference is the loop in Python: the held transition accumulated by hand, the state from the
Discretizer, ``ModularAgent.observe`` then ``act`` drawing from a numpy Generator. The fast loop is a
``Holder`` advanced per env step and a ``Play`` deciding, drawing from the Generator's PCG64 state.
Both run the same scripted episodes (dynamics that answer the action taken, so any different action
shows), through module assignment (a switch of dynamics), entry-table growth, terminal and truncated
ends, frozen learning and a restriction; they must agree on every action, every table bit, the gate,
the generator's state, and what the Play logged."""
import math

import numpy as np
import pytest

import mas.play

from mas import Discretizer, ModularAgent
from mas._rng import restore, state_of
from mas.holding import Holder
from mas.modular_agent import exploration, exploration_rate
from mas.play import KEEP, Play, _error_mean, _pairwise_sum, _reliabilities
from mas.synthetic import TabularMDP
from tests.test_mas_modular_agent import _state as agent_state   # everything observe and act touch

S, A, HOLD = 12, 3, 3
NAMES = ("x", "noise")


def discretizer():
    """State = round(x): obs (s + small noise, anything) lands in bin s."""
    return Discretizer(NAMES, [{"obs": "x", "edges": [k + 0.5 for k in range(S - 1)]}])


def scripted_episode(dynamics, seed, length):
    """An env of ``length`` steps at most: step(action) -> (obs, reward, tau, done, ended)."""
    rng = np.random.default_rng(seed)
    state = {"s": int(rng.integers(S)), "t": 0}

    def obs_of(s):
        return np.array([s + rng.uniform(-0.3, 0.3), rng.normal()], dtype=np.float32)

    def step(action):
        r, s2, tau, done = dynamics.step(state["s"], action, rng)
        if rng.random() < 0.5:
            s2 = state["s"]                               # stay: the action is held on
        state["s"], state["t"] = s2, state["t"] + 1
        return obs_of(s2), r + float(rng.normal()), tau * rng.uniform(0.5, 1.5), done, done or state["t"] >= length

    return obs_of(state["s"]), step


def reference_episode(agent, disc, gen, explore, obs, step):
    """The Python play loop: returns the actions taken per env step and the transitions observed."""
    e0, e_min, h = explore.tolist()

    def rate():
        return exploration_rate(e0, None if math.isnan(e_min) else e_min, h, agent.modules[agent.selected].experience)

    state = disc(obs)
    action, r_sum, tau_sum, n = agent.act(state, rate(), gen), 0.0, 0.0, 0
    actions, observed, used, errors = [], [], {}, []
    while True:
        actions.append(action)
        obs, r, tau, done, ended = step(action)
        r_sum, tau_sum, n = r_sum + r, tau_sum + tau, n + 1
        s2 = disc(obs)
        if s2 == state and not ended and n < HOLD:
            continue
        observed.append((state, action, r_sum, -1 if done else s2, tau_sum, float(done)))
        k = agent.observe(state, action, r_sum, None if done else s2, tau_sum, done)
        used[k] = used.get(k, 0) + 1
        if not math.isnan(agent.last_prediction_error):
            errors.append(agent.last_prediction_error)
        if ended:
            return actions, observed, used, errors
        state, r_sum, tau_sum, n = s2, 0.0, 0.0, 0
        action = agent.act(state, rate(), gen)


def fast_episode(play, rng_state, obs, step):
    actions = []
    action = play.open(play.holder.discretizer(obs))
    while True:
        actions.append(action)
        obs, r, tau, done, ended = step(action)
        decided = play.step(obs, r, tau, ended, done)
        if decided == KEEP:
            continue
        action = play.resolve(decided) if decided < -1 else decided
        if ended:
            assert action == -1
            play.close()
            return actions
        assert action >= 0


def make_agents(selection, learn_by="step", act_on="selected", max_modules=3):
    kw = dict(max_modules=max_modules, min_experience=150, window=8, patience=6, spawn_lock=40, min_visits=0,
              spawn_threshold=0.2, gamma=0.8, selection=selection, learn_by=learn_by, act_on=act_on)
    return ModularAgent(S, A, **kw), ModularAgent(S, A, **kw)


@pytest.mark.parametrize("selection, compiled, kernels, learn_by, act_on, regimes", [
    ("hard", True, 4, "step", "selected", 2), ("hard", True, 1, "step", "selected", 2),
    ("hard", False, 4, "step", "selected", 2), ("soft", True, 4, "step", "selected", 2),
    ("hard", True, 4, "episode", "selected", 2), ("hard", True, 4, "episode", "mixture", 2),
    ("hard", True, 4, "step", "mixture", 2), ("hard", True, 1, "episode", "mixture", 2),
    ("hard", True, 4, "episode", "mixture", 4)])
def test_play_equals_observe_then_act(selection, compiled, kernels, learn_by, act_on, regimes, monkeypatch):
    """(kernels 1: past one module the Play goes on in Python, from the step that assigned the second;
    regimes 4: four dynamics in turn, up to four modules, for the kernels of three and four.)"""
    monkeypatch.setattr(mas.play, "_STEPS", mas.play._STEPS[:kernels])
    fast, slow = make_agents(selection, learn_by, act_on, max_modules=regimes + 1 if regimes > 2 else 3)
    fast.compiled = compiled
    disc = discretizer()
    play = Play(fast, Holder(disc, A, HOLD), exploration(0.3, 0.05, 300.0), np.zeros(6, dtype=np.uint64),
                capacity=4)                                      # small: the log must grow
    gen_fast, gen_slow = np.random.default_rng(11), np.random.default_rng(11)
    left = TabularMDP.ring(S, A, direction=+1, noise=0.2, p_done=0.03)
    right = TabularMDP.ring(S, A, direction=-1, noise=0.2, p_done=0.03)
    far = [TabularMDP.ring(S, A, direction=d, noise=0.2, p_done=0.03) for d in (+1, -1, +4, -4)]
    resolved = 0
    for episode in range(160):
        dynamics = left if episode < 60 or 110 <= episode < 130 else right
        if regimes == 4:
            dynamics = far[min(episode // 30, 3)] if episode < 130 else far[episode % 4]
        if episode == 130:
            for agent in (fast, slow):
                agent.learning = False
        if episode == 145:
            for agent in (fast, slow):
                agent.learning = True
                agent.restrict([0])
        if episode == 150:
            play.explore[:] = exploration(0.5)                   # a fixed rate (evaluation-like)
        for agent in (fast, slow):
            agent.new_episode(clear_window=act_on == "mixture" and episode % 2 == 0)   # (an empty window too)
        explore = play.explore.copy()
        want, observed, used, errors = reference_episode(slow, disc, gen_slow, explore,
                                                         *scripted_episode(dynamics, episode, 40))
        rng_state = state_of(gen_fast, play.rng_state)
        counting = play.resolve
        calls = []
        play.resolve = lambda *a: calls.append(a) or counting(*a)
        got = fast_episode(play, rng_state, *scripted_episode(dynamics, episode, 40))
        del play.resolve
        resolved += len(calls)
        restore(rng_state, gen_fast)
        assert got == want, f"episode {episode}"
        assert agent_state(fast) == agent_state(slow), f"episode {episode}"
        assert gen_fast.bit_generator.state == gen_slow.bit_generator.state
        assert play.transitions().tolist() == [list(t) for t in observed]
        assert play.errors().tolist() == errors
        w = fast._window                                         # the compiled reliabilities, unrounded
        assert _reliabilities(w._ll, w._pos, fast.n_modules, np.empty(fast.n_modules)).tolist() == slow.reliabilities()
        mean = _error_mean(play.rows, len(observed))             # and the error mean as np.mean's, unrounded
        assert (mean == float(np.mean(errors))) if errors else math.isnan(mean)
        summary = play.summary()
        assert summary["reliability"] == [round(r, 6) for r in slow.reliabilities()]
        assert summary["prediction_error"] == (round(float(np.mean(errors)), 6) if errors else None)
        assert summary["module"] == play.most_used() and summary["n_modules"] == slow.n_modules
        assert {k: n for k, n in enumerate(play.used()) if n} == used
        assert play.most_used() == max(used, key=lambda k: (used[k], -list(used).index(k)))
        assert play.holder.acted == np.bincount(want, minlength=A).tolist()
        for agent in (fast, slow):
            if agent.learning:
                agent.end_episode()
                agent.replan(50)
    assert fast.n_modules >= 2 and fast.spawn_steps
    if regimes == 4:
        assert fast.n_modules >= 4, fast.n_modules
    if selection == "hard" and compiled:
        assert resolved > 10                                     # Python finished assignment and growth steps
        assert play.compiled == (fast.n_modules <= kernels)


def test_compiled_error_mean_is_numpys_mean_bit_for_bit():
    """The summary's mean (nan entries skipped) sums in numpy's pairwise order: every length through
    several of numpy's 128-value blocks, with values across six decades so that the order shows."""
    rng = np.random.default_rng(3)
    for n in list(range(0, 300)) + [511, 512, 513, 1000, 1031, 4096]:
        rows = np.zeros((max(n, 1), 7))
        rows[:n, 6] = rng.random(n) * 10.0 ** rng.integers(-3, 3, n)
        rows[:n, 6][rng.random(n) < 0.2] = np.nan
        kept = rows[:n, 6][~np.isnan(rows[:n, 6])]
        mean = _error_mean(rows, n)
        assert (mean == np.mean(kept)) if kept.size else math.isnan(mean), n
        assert _pairwise_sum(kept, 0, kept.size) == np.add.reduce(kept), n


def test_holder_accumulates_until_the_state_changes_or_the_hold_ends():
    disc = discretizer()
    holder = Holder(disc, A, hold=2)
    holder.start(3, 1)
    obs = np.array([3.1, 0.0])
    assert holder.advance(obs, 1.0, 0.1, False) == -1               # same state, 1 of 2 steps
    assert holder.advance(obs, 0.5, 0.2, False) == 3                # the hold ended
    assert (holder.state, holder.action, holder.reward, holder.duration) == (3, 1, 1.5, 0.1 + 0.2)
    holder.start(3, 2)
    assert holder.advance(np.array([4.9, 0.0]), -1.0, 0.1, False) == 5   # a new state
    holder.start(5, 0)
    assert holder.advance(np.array([5.0, 0.0]), 0.0, 0.1, True) == 5     # the episode ended
    assert holder.acted == [1, 2, 1]
    with pytest.raises(ValueError, match="wrong length"):
        holder.advance(np.array([5.0]), 0.0, 0.1, False)
    with pytest.raises(ValueError, match="out of range"):
        holder.start(S, 0)
    with pytest.raises(ValueError, match="out of range"):
        holder.start(0, A)


def test_observe_act_equals_observe_then_act():
    """The one-call decision of the general API (synced every call) against observe + act."""
    rng = np.random.default_rng(0)
    for compiled in (True, False):
        fast, slow = make_agents("hard")
        fast.compiled = compiled
        gen_fast, gen_slow = np.random.default_rng(3), np.random.default_rng(3)
        state = state_of(gen_fast)
        explore = exploration(0.4, 0.02, 200.0)
        for k, t in enumerate(TabularMDP.ring(S, A, noise=0.3, p_done=0.05).transitions(1500, rng)):
            act = k % 7 != 6                                     # (a terminal transition never acts)
            s2 = None if t.done else t.s2
            got = fast.observe_act(t.s, t.a, t.r, s2, t.tau, t.done, act, explore, state)
            selected = slow.observe(t.s, t.a, t.r, s2, t.tau, t.done)
            e = exploration_rate(0.4, 0.02, 200.0, slow.modules[slow.selected].experience)
            want = (selected, slow.act(t.s2, e, gen_slow) if act and not t.done else -1)
            assert got == want, k
            assert agent_state(fast) == agent_state(slow), k
        restore(state, gen_fast)
        assert gen_fast.bit_generator.state == gen_slow.bit_generator.state
        with pytest.raises((IndexError, ValueError), match="s2="):
            fast.observe_act(0, 0, 0.0, S, 1.0, False, True, explore, state)
        assert agent_state(fast) == agent_state(slow)
