"""State abstraction: binning, angle features, hidden bins, encoding, and errors that name the bad thing."""

import math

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
