"""State abstraction: binning, angle features, hidden bins, encoding, and errors that name the bad thing."""

import math

import numpy as np
import pytest

from mas.abstraction import Discretizer

NAMES = ("vis", "u", "v", "b_ball", "b_opp")


def make():
    return Discretizer(NAMES, [
        {"obs": "u", "edges": [-0.5, 0.5], "hidden_when": "vis"},
        {"angle": ["b_ball", "b_opp"], "edges": [-0.2, 0.2]},
    ])


def test_bins_and_mixed_radix_encoding():
    d = make()
    assert d.bins == [4, 3] and d.n_states == 12
    assert d.feature_bins([1, -0.9, 0, 0.0, 0.0]) == [0, 1]
    assert d.feature_bins([1, 0.0, 0, 0.0, 0.3]) == [1, 2]
    assert d.feature_bins([1, 0.7, 0, 0.0, -0.3]) == [2, 0]
    assert d.feature_bins([0, 0.7, 0, 0.0, -0.3]) == [3, 0]  # not visible: the extra bin
    assert d([1, 0.7, 0, 0.0, -0.3]) == 2 * 3 + 0
    seen = {d([vis, u, 0, 0.0, b]) for vis in (0, 1) for u in (-1, 0, 1) for b in (-1, 0, 1)}
    assert seen == set(range(12))
    for s in range(12):
        bins = d.decode(s)
        assert bins[0] * 3 + bins[1] == s


def test_angle_between_bearings_wraps_around_pi():
    d = make()
    # b_ball just below +pi, b_opp just above -pi: 0.2 rad apart through pi, not 2 pi - 0.2.
    assert d.feature_bins([1, 0, 0, math.pi - 0.05, -math.pi + 0.05])[1] == 1
    assert d.feature_bins([1, 0, 0, math.pi - 0.3, -math.pi + 0.1])[1] == 2


@pytest.mark.parametrize("features, message", [
    ([{"obs": "w", "edges": [0]}], "'w'"),
    ([{"obs": "u", "edges": [1, 0]}], "ascending"),
    ([{"obs": "u", "angle": ["u", "v"]}], "exactly one"),
    ([{"obs": "u", "bins": 3}], "bins"),
    ([], "at least one"),
])
def test_bad_feature_specs_are_rejected(features, message):
    with pytest.raises(ValueError, match=message):
        Discretizer(NAMES, features)


def test_compiled_state_index_is_the_mixed_radix_of_feature_bins():
    """The compiled __call__ equals the Python specification on random observations, float32 and float64."""
    d = Discretizer(NAMES, [
        {"obs": "u", "edges": [-0.5, 0.0, 0.5], "hidden_when": "vis"},
        {"angle": ["b_ball", "b_opp"], "edges": [-1.0, -0.2, 0.2, 1.0]},
        {"obs": "v", "edges": [0.0]},
    ])
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(3000):
        obs = [float(rng.integers(2)), *rng.uniform(-4.0, 4.0, size=len(NAMES) - 1)]
        if rng.random() < 0.1:
            obs[1] = [-0.5, 0.0, 0.5][int(rng.integers(3))]      # exactly on an edge
        bins = d.feature_bins(obs)
        want = (bins[0] * d.bins[1] + bins[1]) * d.bins[2] + bins[2]
        assert d(obs) == d(np.array(obs)) == want
        obs32 = np.array(obs, dtype=np.float32)
        assert d(obs32) == (lambda b: (b[0] * d.bins[1] + b[1]) * d.bins[2] + b[2])(d.feature_bins(obs32.tolist()))
        seen.add(want)
    assert len(seen) == d.n_states    # every state was reached and compared
    with pytest.raises(ValueError, match="observation of"):
        d([0.0, 1.0])
