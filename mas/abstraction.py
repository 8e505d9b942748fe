"""State abstraction: from an agent's observation vector to one discrete state index.

The paper builds tabular states from a few task-specific image features (§2.4, §3.1): the ball's
position on the normal image, the angle between the ball and the interceptor, the angles between
the ball and each receiver, quantized coarsely. A `Discretizer` does exactly that from *named*
observation entries, so it knows nothing of the simulator: the caller passes the observation's
names (the game documents them) and a list of features:

    {"obs": "ball_v", "edges": [-0.4, 0.2]}                       # value of one entry, binned
    {"angle": ["ball_bearing", "interceptor_bearing"], "edges": [-0.6, -0.2, 0.2, 0.6]}
                                                                  # wrap(b - a), binned
    {"obs": "ball_u", "edges": [...], "hidden_when": "ball_visible"}
                                                                  # an extra bin when that entry is 0

`edges` are ascending bin boundaries: a value v falls in bin `bisect_right(edges, v)`, so k edges
give k + 1 bins. The state index is the mixed-radix number of the feature bins (first feature most
significant); `n_states` is the product of the bin counts.

`feature_bins` is the specification in plain Python; calling the Discretizer computes the state in one
compiled call (`_state_index`, the same arithmetic: numba's float `%` and the bisection are Python's),
since the learners discretise every observation of every step.
"""

from __future__ import annotations

from bisect import bisect_right
import math
from typing import Any, Sequence

import numpy as np
from numba import njit


def wrap(a: float) -> float:
    """Angle wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Discretizer:
    """Maps observation vectors to state indices in [0, n_states)."""

    def __init__(self, obs_names: Sequence[str], features: Sequence[dict[str, Any]]):
        self.obs_names = tuple(obs_names)
        index = {name: i for i, name in enumerate(self.obs_names)}
        if not features:
            raise ValueError("a Discretizer needs at least one feature")

        def lookup(name: str, where: str) -> int:
            if name not in index:
                raise ValueError(f"{where}: unknown observation entry {name!r}; known: {list(self.obs_names)}")
            return index[name]

        self._features = []
        self.bins: list[int] = []
        for k, f in enumerate(features):
            where = f"feature {k}"
            unknown = set(f) - {"obs", "angle", "edges", "hidden_when"}
            if unknown:
                raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
            if ("obs" in f) == ("angle" in f):
                raise ValueError(f"{where}: give exactly one of 'obs' or 'angle'")
            edges = [float(e) for e in f.get("edges", [])]
            if any(b <= a for a, b in zip(edges, edges[1:])):
                raise ValueError(f"{where}: edges must be strictly ascending, got {edges}")
            if "obs" in f:
                src = (lookup(f["obs"], where),)
            else:
                pair = f["angle"]
                if len(pair) != 2:
                    raise ValueError(f"{where}: 'angle' needs two bearing entries")
                src = (lookup(pair[0], where), lookup(pair[1], where))
            hidden = lookup(f["hidden_when"], where) if f.get("hidden_when") else None
            self._features.append((src, edges, hidden))
            self.bins.append(len(edges) + 1 + (hidden is not None))
        self.n_states = math.prod(self.bins)
        starts = [0]
        for f in self._features:
            starts.append(starts[-1] + len(f[1]))
        # per feature: first entry, second entry (-1: a plain value), hidden_when entry (-1: none),
        # bin count, its edges' slice [lo, hi) of the flat edge array
        self._meta = np.array([[f[0][0], f[0][1] if len(f[0]) == 2 else -1, -1 if f[2] is None else f[2], n, lo, hi]
                               for f, n, lo, hi in zip(self._features, self.bins, starts, starts[1:])],
                              dtype=np.int64)
        self._edges = np.array([e for f in self._features for e in f[1]], dtype=np.float64)

    def feature_bins(self, obs: Sequence[float]) -> list[int]:
        """The bin of every feature for one observation."""
        out = []
        for (src, edges, hidden), n in zip(self._features, self.bins):
            if hidden is not None and obs[hidden] == 0.0:
                out.append(n - 1)
                continue
            v = float(obs[src[0]]) if len(src) == 1 else wrap(float(obs[src[1]]) - float(obs[src[0]]))
            out.append(bisect_right(edges, v))
        return out

    def __call__(self, obs: Sequence[float]) -> int:
        """The state index of ``obs`` (``feature_bins`` in mixed radix)."""
        if len(obs) != len(self.obs_names):   # the kernel does not bounds-check
            raise ValueError(f"expected an observation of {len(self.obs_names)} entries, got {len(obs)}")
        try:
            return _state_index(obs, self._meta, self._edges)
        except TypeError:                      # not a contiguous float32/float64 vector
            return _state_index(np.ascontiguousarray(obs, dtype=np.float64).reshape(-1), self._meta, self._edges)

    def decode(self, state: int) -> list[int]:
        """Feature bins of a state index (inverse of the mixed-radix encoding)."""
        if not 0 <= state < self.n_states:
            raise ValueError(f"state {state} out of range [0, {self.n_states})")
        out = []
        for n in reversed(self.bins):
            state, b = divmod(state, n)
            out.append(b)
        return out[::-1]


_SIG = "int64({}[::1], int64[:, ::1], float64[::1])"


@njit(cache=True)
def state_of(obs, meta, edges):
    """The state index of ``obs`` from a Discretizer's ``_meta`` and ``_edges``: per feature its bin (as
    ``feature_bins``), mixed radix; for other kernels (``mas.holding``)."""
    pi, two_pi = math.pi, 2.0 * math.pi
    s = 0
    for f in range(meta.shape[0]):
        first, second, hidden, n, lo, hi = meta[f, 0], meta[f, 1], meta[f, 2], meta[f, 3], meta[f, 4], meta[f, 5]
        if hidden >= 0 and obs[hidden] == 0.0:
            s = s * n + n - 1
            continue
        if second < 0:
            v = float(obs[first])
        else:
            v = (float(obs[second]) - float(obs[first]) + pi) % two_pi - pi
        a, b = lo, hi
        while a < b:                      # bisect_right(edges[lo:hi], v)
            mid = (a + b) // 2
            if v < edges[mid]:
                b = mid
            else:
                a = mid + 1
        s = s * n + (a - lo)
    return s


@njit([_SIG.format("float32"), _SIG.format("float64")], cache=True)
def _state_index(obs, meta, edges):
    """``Discretizer.__call__`` compiled."""
    return state_of(obs, meta, edges)
