"""Planner: value iteration against exact solutions, prioritized sweeping against VI, semi-Markov discount."""
import itertools

import numpy as np
import pytest

from mas import ForwardModel, LearningModule, Planner
from mas.planner import greedy_index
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


def test_compiled_greedy_is_greedy_index_with_the_same_draws():
    """Planner.greedy (one compiled scan) picks what greedy_index picks on the row, with the same draw."""
    planner = Planner(ForwardModel(50, 6), gamma=GAMMA)
    rng = np.random.default_rng(4)
    planner._Q[...] = rng.integers(-2, 2, size=(50, 6)) * 0.5   # many ties, including -0.0 == 0.0
    planner._Q[3] = [-0.0, 0.0, -1.0, 0.0, -0.0, -1.0]
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    for s in list(range(50)) * 4:
        assert planner.greedy(s, a) == greedy_index(planner.q_values(s), b)
        assert planner.greedy(s) == greedy_index(planner.q_values(s))
    assert a.bit_generator.state == b.bit_generator.state
    with pytest.raises(IndexError, match="s=50"):
        planner.greedy(50)


def test_invalid_hyperparameters():
    with pytest.raises(ValueError):
        Planner(ForwardModel(2, 2), gamma=1.0)
    with pytest.raises(ValueError):
        Planner(ForwardModel(2, 2), theta=0.0)


# ----------------------------------------------------------------- the compiled planner is exact
class ReferencePlanner:
    """The pure-Python prioritized sweeping that ``mas._sweep`` replaced (heapq, dict weights).

    The compiled planner must reproduce its Q, V, U, queue sizes and backup counts bit for bit."""

    def __init__(self, model, gamma, q_init, n_backups, theta):
        import heapq
        self.heapq, self.m = heapq, model
        self.gamma, self.n_backups, self.theta = gamma, n_backups, theta
        S, A = model.n_states, model.n_actions
        self.Q = [[q_init] * A for _ in range(S)]
        self.V = [q_init] * S + [0.0]
        self.U = list(self.V)
        self.pw = [{} for _ in range(S + 1)]
        self.heap, self.queued, self.best = [], [0.0] * (S + 1), [0] * S

    def recompute(self, sa):
        m = self.m
        s, a = divmod(sa, m.n_actions)
        n = float(m.n[s, a])
        coef = self.gamma ** (float(m.tau_sum[s, a]) / n) / n
        acc = 0.0
        for x, c in m.successors(sa).items():
            acc += c * self.U[x]
            if x != m.terminal:
                self.pw[x].setdefault(s, {})[a] = coef * c
        self.Q[s][a] = float(m.r_sum[s, a]) / n + coef * acc

    def refresh(self, s):
        row = self.Q[s]
        v = max(row)
        self.V[s], self.best[s] = v, row.index(v)
        prio = abs(v - self.U[s])
        if prio > self.theta and prio > self.queued[s]:
            self.queued[s] = prio
            self.heapq.heappush(self.heap, (-prio, s))

    def update(self, sa):
        self.recompute(sa)
        self.refresh(sa // self.m.n_actions)
        return self.sweep(self.n_backups)

    def sweep(self, limit=None):
        V, U, Q, heap, theta = self.V, self.U, self.Q, self.heap, self.theta
        limit = len(V) * 1_000_000 if limit is None else limit
        done = 0
        while heap and done < limit:
            x = self.heapq.heappop(heap)[1]
            self.queued[x] = 0.0
            delta = V[x] - U[x]
            if -theta <= delta <= theta:
                continue
            U[x] = V[x]
            done += 1
            for p, into in self.pw[x].items():
                row, vp, bp, dropped = Q[p], V[p], self.best[p], False
                for b, w in into.items():
                    q = row[b] + w * delta
                    row[b] = q
                    if q >= vp:
                        vp, bp, dropped = q, b, False
                    elif b == bp:
                        dropped = True
                if dropped:
                    vp = max(row)
                    bp = row.index(vp)
                V[p], self.best[p] = vp, bp
                done += len(into)
                prio = abs(vp - U[p])
                if prio > theta and prio > self.queued[p]:
                    self.queued[p] = prio
                    self.heapq.heappush(heap, (-prio, p))
        if len(heap) > 4 * len(V):
            prio = np.abs(np.array(V) - np.array(U))
            prio[prio <= theta] = 0.0
            self.queued = prio.tolist()
            self.best = np.array(Q).argmax(axis=1).tolist()
            self.heap = [(-float(prio[i]), int(i)) for i in np.flatnonzero(prio)]
            self.heapq.heapify(self.heap)
        return done


def _random_stream(seed, n=2500):
    rng = np.random.default_rng(seed)
    S, A = int(rng.integers(3, 30)), int(rng.integers(1, 6))
    mdp = TabularMDP.random(S, A, k=int(rng.integers(1, 5)), rng=rng, p_done=0.05)
    taus = rng.choice([1.0, 2.0, 3.5], size=n)
    weights = rng.choice([1.0, 0.5, 0.25], size=n) if seed % 2 else np.ones(n)
    stream = [(s, a, r, s2, float(tau), done) for (s, a, r, s2, _, done), tau in zip(mdp.transitions(n, rng), taus)]
    return S, A, stream, weights.tolist()


@pytest.mark.parametrize("seed", range(8))
def test_compiled_sweeping_is_bit_identical_to_the_python_reference(seed):
    S, A, stream, weights = _random_stream(seed)
    kw = dict(gamma=GAMMA, q_init=[0.0, 1.5][seed % 2], n_backups=int(seed * 3), theta=[1e-9, 1e-4][seed % 2 == 0])
    module = LearningModule(S, A, **kw)
    ref = ReferencePlanner(module.model, kw["gamma"], kw["q_init"], kw["n_backups"], kw["theta"])
    for k, (t, w) in enumerate(zip(stream, weights)):
        sa = module.model.update(t[0], t[1], t[2], t[3], t[4], t[5], w)
        assert module.planner.update_index(sa) == ref.update(sa)
        assert module.planner.pending() == len(ref.heap)
        if k % 400 == 399:
            assert module.replan() == ref.sweep()
    assert module.planner.Q.tobytes() == np.array(ref.Q).tobytes()
    assert module.planner.V.tobytes() == np.array(ref.V).tobytes()
    assert module.planner.export()["U"].tobytes() == np.array(ref.U).tobytes()
    assert module.planner.backups > 0


def test_heap_growth_continues_the_sweep_exactly():
    S, A, stream, _ = _random_stream(5, n=3000)
    small, big = (LearningModule(S, A, gamma=GAMMA, n_backups=0, theta=1e-12) for _ in range(2))
    for t in stream:
        small.observe(t)
        big.observe(t)
    size = big.planner.pending()
    assert size > S + 2                                # n_backups=0: only the drain below sweeps
    small.planner._heap = small.planner._heap[:size + S + 1].copy()   # room for one state's pushes
    assert small.replan() == big.replan() > 0
    assert len(small.planner._heap) > size + S + 1     # it grew
    assert small.planner.Q.tobytes() == big.planner.Q.tobytes()
    assert small.planner.pending() == big.planner.pending() == 0


@pytest.mark.parametrize("n_backups", [1, 30])
def test_learn_rows_equals_learning_one_by_one(n_backups):
    """Planner.learn_rows (a batch in compiled calls: learning by episode's end) against observe per
    transition, with fractional experience, a heap too small for the sweeps (they must grow it) and, with
    one backup per transition, queues that outgrow 4 (S + 1) entries (they are rebuilt)."""
    S, A, stream, _ = _random_stream(3, n=2000)
    one, batch = (LearningModule(S, A, gamma=GAMMA, n_backups=n_backups, theta=1e-9) for _ in range(2))
    for module in (one, batch):
        module.observe(stream[0], weight=0.3)
    one.planner._heap = one.planner._heap[:S + 2].copy()
    batch.planner._heap = batch.planner._heap[:S + 2].copy()
    finish, stops = batch.planner._finish, []
    batch.planner._finish = lambda r, limit: (stops.append(r), finish(r, limit))[1]
    for t in stream[1:]:
        one.observe(t)
    T = np.array([(s, a, r, S if done else s2, tau) for s, a, r, s2, tau, done in stream[1:]])
    before = batch.planner.backups
    backups = batch.planner.learn_rows(T)
    assert -1 in stops and (n_backups > 1 or min(stops) < -1)
    assert backups == batch.planner.backups - before and batch.planner.backups == one.planner.backups
    assert batch.model.total == one.model.total
    p, q = one.planner, batch.planner
    assert p._F.tobytes() == q._F.tobytes() and p._I.tobytes() == q._I.tobytes()
    assert p.pending() == q.pending() and p._heap[:p.pending()].tobytes() == q._heap[:q.pending()].tobytes()
    assert one.model._stats.tobytes() == batch.model._stats.tobytes()
    assert one.model._n_ent == batch.model._n_ent
    n = one.model._n_ent
    assert one.model._ent[:n].tobytes() == batch.model._ent[:n].tobytes()
    assert one.model._cnt[:n].tobytes() == batch.model._cnt[:n].tobytes()


def test_snapshot_round_trip_and_pickle_keep_the_tables_live():
    import pickle
    S, A, stream, weights = _random_stream(3)
    module = LearningModule(S, A, gamma=GAMMA, n_backups=5, theta=1e-9)
    for t, w in zip(stream[:1500], weights):
        module.observe(t, weight=w)
    clone = LearningModule.from_snapshot(module.export())
    for name in ("Q", "V"):
        assert getattr(clone.planner, name).tobytes() == getattr(module.planner, name).tobytes()
    assert clone.planner.export()["U"].tobytes() == module.planner.export()["U"].tobytes()
    assert all(np.array_equal(x, y) for x, y in zip(clone.model.triplets(), module.model.triplets()))
    copy = pickle.loads(pickle.dumps(module))
    for t in stream[1500:]:
        module.observe(t)
        copy.observe(t)                                # the unpickled views still share the kernels' arrays
    module.replan()
    copy.replan()
    assert copy.planner.Q.tobytes() == module.planner.Q.tobytes()
    assert copy.model.n.tobytes() == module.model.n.tobytes() and copy.model.total == module.model.total
    assert np.abs(copy.planner.Q - clone.planner.Q).max() > 0   # it did keep learning


def test_loads_a_hand_made_snapshot_of_the_unchanged_format():
    # the dict an older version exported for MDP (format unchanged: versioned artifacts must load)
    S, A = 3, 2
    counts = {(0, 1): 2.0, (0, 0): 1.0, (1, 2): 1.0, (2, 0): 1.0, (2, 2): 3.0, (3, 3): 1.0, (4, 2): 1.0,
              (5, 0): 1.0, (5, 3): 1.0}
    keys = sorted(counts)
    n, r_sum, tau_sum = np.zeros((S, A)), np.zeros((S, A)), np.zeros((S, A))
    for (s, a), (outs, r) in MDP.items():
        c = sum(k for _, k in outs)
        n[s, a], r_sum[s, a], tau_sum[s, a] = c, r * c, c
    model_snap = {"kind": "ForwardModel", "n_states": S, "n_actions": A, "prior": 1.0, "total": float(n.sum()),
                  "n": n, "r_sum": r_sum, "tau_sum": tau_sum,
                  "next_sa": np.array([k[0] for k in keys]), "next_s2": np.array([k[1] for k in keys]),
                  "next_count": np.array([counts[k] for k in keys])}
    reference = Planner(fill(ForwardModel(S, A)), gamma=GAMMA, theta=1e-9)
    snap = {"kind": "LearningModule", "n_states": S, "n_actions": A, "model": model_snap,
            "planner": {"kind": "Planner", "n_states": S, "n_actions": A, "gamma": GAMMA, "q_init": 0.0,
                        "n_backups": 30, "theta": 1e-9, "Q": reference.Q, "V": reference.V,
                        "U": reference.export()["U"]}}
    module = LearningModule.from_snapshot(snap)
    assert module.model.successors(0) == {1: 2.0, 0: 1.0}
    assert module.model.predecessors(2) == {1, 2, 4} and module.model.predecessors(3) == {3, 5}
    assert module.model.prob(1, 0, 2) == pytest.approx(3.25 / 5)
    np.testing.assert_array_equal(module.planner.Q, reference.Q)
    np.testing.assert_array_equal(module.planner.V, reference.V)
    for k, v in model_snap.items():
        got = module.model.export()[k]
        assert np.array_equal(got, v) if isinstance(v, np.ndarray) else got == v
