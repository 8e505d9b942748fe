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
