"""ForwardModel: counts, Dirichlet-prior probabilities, likelihoods and terminal handling, exact numbers."""
import math

import numpy as np
import pytest

from mas import ForwardModel, Transition


@pytest.fixture
def model():
    m = ForwardModel(3, 2, prior=1.0)          # prior spreads 1/4 over the 3 states + terminal
    m.update(0, 0, 1.0, 1, tau=1.0)
    m.update(0, 0, 0.0, 1, tau=2.0)
    m.update(0, 0, 2.0, 2, tau=3.0)
    m.update(0, 1, 5.0, 2, tau=4.0, done=True)   # s2 ignored: goes to the terminal
    return m


def test_counts_rewards_durations(model):
    assert model.visits(0, 0) == 3 and model.visits(0, 1) == 1 and model.visits(1, 0) == 0
    assert model.total == 4
    assert model.reward(0, 0) == pytest.approx(1.0)
    assert model.duration(0, 0) == pytest.approx(2.0)
    assert model.reward(0, 1) == 5.0 and model.duration(0, 1) == 4.0
    assert model.reward(2, 1) == 0.0 and model.duration(2, 1) == 1.0
    assert model.successors(0) == {1: 2.0, 2: 1.0}
    assert model.successors(1) == {3: 1.0}           # terminal index == n_states
    assert model.predecessors(1) == {0} and model.predecessors(model.terminal) == {1}


def test_posterior_probabilities_exact(model):
    assert model.prob(0, 0, 1) == pytest.approx(2.25 / 4)
    assert model.prob(0, 0, 2) == pytest.approx(1.25 / 4)
    assert model.prob(0, 0, 0) == pytest.approx(0.25 / 4)
    assert model.prob(0, 0, 0, done=True) == pytest.approx(0.25 / 4)
    assert model.prob(0, 1, 0, done=True) == pytest.approx(1.25 / 2)
    assert model.prob(0, 1, model.terminal) == pytest.approx(1.25 / 2)
    assert model.prob(0, 1, 2) == pytest.approx(0.25 / 2)   # the s2 given with done was not counted
    assert model.prob(2, 0, 1) == pytest.approx(0.25)        # unvisited: uniform over 4 outcomes
    np.testing.assert_allclose(model.distribution(0, 0), [0.0625, 0.5625, 0.3125, 0.0625])
    for s in range(3):
        for a in range(2):
            assert model.distribution(s, a).sum() == pytest.approx(1.0)


def test_log_likelihood_and_prediction_error(model):
    window = [Transition(0, 0, 0.0, 1), Transition(0, 1, 0.0, 0, 1.0, True), (2, 1, 0.0, 0, 1.0, False)]
    want = math.log(0.5625) + math.log(0.625) + math.log(0.25)
    assert model.log_likelihood(window) == pytest.approx(want)
    assert model.log_prob(0, 0, 2) == pytest.approx(math.log(0.3125))
    assert model.prediction_error(0, 0, 1) == pytest.approx(1 - 0.5625)
    assert model.prediction_error(0, 0, 0) == pytest.approx(1 - 0.0625)


def test_weighted_update_and_prior_strength():
    m = ForwardModel(4, 1, prior=5.0)
    m.update(0, 0, 2.0, 3, weight=0.5)
    m.update(0, 0, 4.0, 3, weight=1.5)
    assert m.visits(0, 0) == 2.0
    assert m.reward(0, 0) == pytest.approx((0.5 * 2 + 1.5 * 4) / 2)
    assert m.prob(0, 0, 3) == pytest.approx((2.0 + 1.0) / 7.0)


def test_invalid_inputs_rejected():
    with pytest.raises(ValueError):
        ForwardModel(3, 2, prior=0.0)
    m = ForwardModel(3, 2)
    with pytest.raises(IndexError):
        m.update(3, 0, 0.0, 1)
    with pytest.raises(IndexError):
        m.update(0, -1, 0.0, 1)
    with pytest.raises(IndexError):
        m.update(0, 0, 0.0, 3)             # s2 == terminal index is not a legal state
    with pytest.raises(ValueError):
        m.update(0, 0, 0.0, 1, tau=0.0)
    assert m.total == 0 and m.visits(0, 0) == 0


def test_entry_table_grows_and_keeps_first_count_order():
    m = ForwardModel(50, 3)
    rng = np.random.default_rng(0)
    want: dict[int, dict[int, float]] = {}
    for _ in range(2000):                            # far past the initial 16 entries
        s, a, s2, w = int(rng.integers(50)), int(rng.integers(3)), int(rng.integers(50)), float(rng.random() + 0.1)
        done = rng.random() < 0.05
        m.update(s, a, 0.0, s2, weight=w, done=done)
        row = want.setdefault(s * 3 + a, {})
        key = m.terminal if done else s2
        row[key] = row.get(key, 0.0) + w
    for sa in range(150):
        assert list(m.successors(sa).items()) == list(want.get(sa, {}).items())   # order and exact sums
    for x in range(51):
        assert m.predecessors(x) == {sa for sa, row in want.items() if x in row}
    sa, s2, c = m.triplets()
    assert list(zip(sa.tolist(), s2.tolist(), c.tolist())) == [(k, x, want[k][x]) for k in sorted(want)
                                                               for x in sorted(want[k])]


def test_merge_equals_adding_the_counts_one_by_one():
    rng = np.random.default_rng(1)
    base = ForwardModel(8, 2)
    want: dict[int, dict[int, float]] = {}   # plain-Python reference: sa -> {s2: count}, first-count order
    for _ in range(60):
        t = (int(rng.integers(8)), int(rng.integers(2)), 1.0, int(rng.integers(8)), 1.0, bool(rng.random() < 0.1))
        sa = base.update(*t)
        x = 8 if t[5] else t[3]
        want.setdefault(sa, {})[x] = want.get(sa, {}).get(x, 0.0) + 1.0
    other = ForwardModel(8, 2)
    for _ in range(80):
        other.update(int(rng.integers(8)), int(rng.integers(2)), 0.5, int(rng.integers(8)), 2.0)
    snap = other.export()
    # unsorted, with a repeated (sa, s2): the merge must add in the given order like a loop would
    perm = rng.permutation(len(snap["next_sa"]))
    snap = dict(snap, next_sa=np.append(snap["next_sa"][perm], snap["next_sa"][perm[0]]),
                next_s2=np.append(snap["next_s2"][perm], snap["next_s2"][perm[0]]),
                next_count=np.append(snap["next_count"][perm], 0.125))
    n_before = base.n.copy()
    changed = base.merge(snap)
    for sa, s2, c in zip(snap["next_sa"].tolist(), snap["next_s2"].tolist(), snap["next_count"].tolist()):
        row = want.setdefault(sa, {})
        row[s2] = row.get(s2, 0.0) + c
    np.testing.assert_array_equal(changed, np.unique(snap["next_sa"]))
    np.testing.assert_array_equal(base.n, n_before + snap["n"])
    for sa in range(16):
        assert list(base.successors(sa).items()) == list(want.get(sa, {}).items())
    for x in range(9):
        assert base.predecessors(x) == {sa for sa, row in want.items() if x in row}
    s, a = divmod(int(snap["next_sa"][perm[0]]), 2)
    x = int(snap["next_s2"][perm[0]])
    assert base.prob(s, a, x) == (want[s * 2 + a][x] + 1.0 / 9) / (float(base.n[s, a]) + 1.0)
    fresh = ForwardModel.from_snapshot(base.export())
    for a, b in zip(fresh.triplets(), base.triplets()):
        np.testing.assert_array_equal(a, b)


def test_merge_accepts_read_only_snapshot_arrays():
    m = ForwardModel(3, 2)
    m.update(0, 0, 1.0, 1)
    snap = m.export()
    for v in snap.values():
        if isinstance(v, np.ndarray):
            v.flags.writeable = False                  # e.g. arrays from Ray's object store
    clone = ForwardModel.from_snapshot(snap)
    clone.merge(snap)
    assert clone.successors(0) == {1: 2.0}


def test_prob_of_an_out_of_range_next_state_is_the_prior():
    m = ForwardModel(3, 2)
    m.update(0, 1, 0.0, 0, done=True)                # entry (sa=1, terminal)
    m.update(1, 0, 0.0, 0)                           # entry (sa=2, s'=0): key 2 * 4 + 0
    assert m.prob(1, 0, -1) == m.prob(0, 1, 4) == pytest.approx(0.25 / 2)   # no aliasing of keys
