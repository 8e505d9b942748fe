"""Planner: value iteration against exact solutions, prioritized sweeping against VI, semi-Markov discount."""
import itertools

import numpy as np
import pytest

from mas import ForwardModel, LearningModule, Planner
from mas.synthetic import TabularMDP

GAMMA = 0.9
# 3-state, 2-action MDP as (s, a) -> [(s2 or None for terminal, count)], reward.
# Counts give the ML probabilities the planner uses, e.g. 2 of 3 -> 2/3.
MDP = {
    (0, 0): ([(1, 2), (0, 1)], 0.0),
    (0, 1): ([(2, 1)], -0.5),
    (1, 0): ([(0, 1), (2, 3)], 1.0),
    (1, 1): ([(None, 1)], 2.0),
    (2, 0): ([(2, 1)], 0.3),
    (2, 1): ([(0, 1), (None, 1)], 1.5),
}


def fill(model):
    for (s, a), (outs, r) in MDP.items():
        for s2, c in outs:
            for _ in range(c):
                model.update(s, a, r, 0 if s2 is None else s2, done=s2 is None)
    return model


def exact_tables():
    """P[s,a,s'] over non-terminal states (terminal mass dropped) and R[s,a] from MDP."""
    P, R = np.zeros((3, 2, 3)), np.zeros((3, 2))
    for (s, a), (outs, r) in MDP.items():
        total = sum(c for _, c in outs)
        for s2, c in outs:
            if s2 is not None:
                P[s, a, s2] += c / total
        R[s, a] = r
    return P, R


def policy_value(P, R, policy):
    idx = np.arange(3)
    return np.linalg.solve(np.eye(3) - GAMMA * P[idx, policy], R[idx, policy])


def test_value_iteration_matches_brute_force_optimum():
    P, R = exact_tables()
    values = {pi: policy_value(P, R, np.array(pi)) for pi in itertools.product(range(2), repeat=3)}
    v_star = np.max(np.stack(list(values.values())), axis=0)
    best = [pi for pi, v in values.items() if np.allclose(v, v_star, atol=1e-12)]
    assert len(best) == 1                         # a unique optimal policy attains the max everywhere
    planner = Planner(fill(ForwardModel(3, 2)), gamma=GAMMA, theta=1e-12)
    planner.value_iteration(tol=1e-13)
    np.testing.assert_allclose(planner.V[:3], v_star, atol=1e-10)
    assert planner.V[3] == 0.0                      # terminal
    np.testing.assert_allclose(planner.Q, R + GAMMA * P @ v_star, atol=1e-10)
    assert tuple(planner.greedy(s) for s in range(3)) == best[0]


def test_fixed_policy_q_is_consistent_with_linear_solve():
    P, R = exact_tables()
    planner = Planner(fill(ForwardModel(3, 2)), gamma=GAMMA)
    planner.value_iteration(tol=1e-13)
    pi = np.array([planner.greedy(s) for s in range(3)])
    np.testing.assert_allclose(planner.Q[np.arange(3), pi], policy_value(P, R, pi), atol=1e-10)


def test_prioritized_sweeping_converges_to_value_iteration():
    rng = np.random.default_rng(3)
    mdp = TabularMDP.random(40, 4, k=3, rng=rng, p_done=0.05)
    data = mdp.transitions(4000, rng)
    ps = LearningModule(40, 4, gamma=GAMMA, n_backups=5, theta=1e-11)
    for t in data:
        ps.observe(t)
    assert ps.planner.backups > 0
    ps.replan()                                     # drain the queue
    vi = Planner(ps.model, gamma=GAMMA, theta=1e-11)
    vi.value_iteration(tol=1e-13)
    np.testing.assert_allclose(ps.planner.Q, vi.Q, atol=1e-8)
    assert np.abs(ps.planner.Q).max() > 0.5          # a non-trivial solution


def test_bounded_sweeps_are_bounded_and_q_init_for_unvisited():
    rng = np.random.default_rng(1)
    mdp = TabularMDP.random(12, 3, k=3, rng=rng)
    module = LearningModule(12, 4, gamma=GAMMA, q_init=7.0, n_backups=4, theta=1e-9)
    done, queued = [], []
    for t in mdp.transitions(300, rng):
        done.append(module.observe(t))
        queued.append(module.planner.pending())
        max_preds = max(len(module.model.predecessors(s)) for s in range(12))
        assert done[-1] <= 4 + max_preds          # the budget, overshot by one state at most
    assert max(queued) > 0                        # the budget did bind: work was left queued
    Q = module.planner.Q
    assert np.all(Q[:, 3] == 7.0)                 # action 3 never tried: q_init
    visited = module.model.n > 0
    assert visited.sum() > 20 and np.all(Q[visited] != 7.0)


def test_semi_markov_discount_uses_mean_duration():
    m = ForwardModel(3, 1)
    m.update(0, 0, 1.0, 1, tau=3.0)
    m.update(1, 0, 10.0, 0, tau=1.0, done=True)
    m.update(2, 0, 0.0, 1, tau=1.0)
    m.update(2, 0, 0.0, 1, tau=3.0)                  # mean duration 2
    planner = Planner(m, gamma=GAMMA)
    planner.value_iteration(tol=1e-14)
    assert planner.Q[1, 0] == pytest.approx(10.0)
    assert planner.Q[0, 0] == pytest.approx(1.0 + GAMMA ** 3 * 10.0)
    assert planner.Q[2, 0] == pytest.approx(GAMMA ** 2 * 10.0)
    # the incremental path computes the same numbers
    module = LearningModule(3, 1, gamma=GAMMA)
    for t in [(1, 0, 10.0, 0, 1.0, True), (0, 0, 1.0, 1, 3.0, False), (2, 0, 0.0, 1, 1.0, False),
              (2, 0, 0.0, 1, 3.0, False)]:
        module.observe(t)
    module.replan()
    np.testing.assert_allclose(module.planner.Q, planner.Q, atol=1e-12)


def test_greedy_tie_breaking_and_epsilon():
    planner = Planner(ForwardModel(2, 4), gamma=GAMMA)
    rng = np.random.default_rng(0)
    picks = np.bincount([planner.greedy(0, rng) for _ in range(4000)], minlength=4)
    assert picks.min() > 850                          # all four tied actions, about 1000 each
    assert planner.greedy(0) == 0                     # no rng: first of the ties
    m = fill(ForwardModel(3, 2))
    p = Planner(m, gamma=GAMMA)
    best = p.greedy(1)
    assert all(p.epsilon_greedy(1, 0.0, rng) == best for _ in range(100))
    explore = np.bincount([p.epsilon_greedy(1, 1.0, rng) for _ in range(2000)], minlength=2)
    assert explore.min() > 900


def test_invalid_hyperparameters():
    with pytest.raises(ValueError):
        Planner(ForwardModel(2, 2), gamma=1.0)
    with pytest.raises(ValueError):
        Planner(ForwardModel(2, 2), theta=0.0)
