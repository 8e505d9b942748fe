"""The gate's per-decision inputs in one compiled call: the nine behaviour-module states of an observation.

``mas.estimation`` is the specification (``pass_features``, ``shot_features``, ``Scene.seen_from`` +
``receive_features``, each binned by a ``FeatureBins``); this is the same arithmetic as one numba
kernel, because the gate evaluates it at every decision, where Python's per-call cost dominates. Operation
order is kept (numba compiles without fastmath: no reassociation, no fused multiply-add) so the
positions, distances and clearances are the Python ones; the one library difference is ``math.hypot``
(CPython's own correctly-rounded ``vector_norm`` vs the C library's ``hypot``, both within one ulp),
which can move a state only for a distance within an ulp of a bin edge. ``tests/test_gate.py`` checks
the states against the Python path on real and random observations.

Inputs: the observation's (bearing, distance) index pairs in the order ball, receivers 1-4,
defenders 1-4, goal, left post, right post (``pairs(layout)``); each module's bin edges flattened
(``packed_edges``). Output: states[0:4] the pass module's state for receivers 1-4, states[4] the shoot
module's, states[5:9] (with ``estimators``) the receive module's state of receiver i's reconstructed view.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from mas.estimation import MAX_RANGE, N_DEFENDERS, N_RECEIVERS, FeatureBins, ObsLayout

_BALL, _RECV, _DEF, _GOAL, _LPOST, _RPOST = 0, 1, 1 + N_RECEIVERS, 1 + N_RECEIVERS + N_DEFENDERS, 10, 11
_N_POINTS = 12
_OPEN_GOAL_POINTS = 5     # mas.estimation.open_goal_point's n
_AHEAD_WIDTH = 2.0        # mas.estimation.defenders_ahead's width


def pairs(layout: ObsLayout) -> np.ndarray:
    """(12, 2) int64: the observation indices of (bearing, distance) of each object the features use."""
    rows = [layout.ball, *layout.receivers, *layout.defenders, layout.goal, layout.left_post, layout.right_post]
    assert len(rows) == _N_POINTS
    return np.array(rows, dtype=np.int64)


def packed_edges(bins: FeatureBins) -> tuple[np.ndarray, np.ndarray]:
    """A ``FeatureBins``' edges as one float64 array and the int64 start of each feature's edges (+ end)."""
    flat = np.array([e for es in bins.edges for e in es], dtype=np.float64)
    starts = np.cumsum([0] + [len(es) for es in bins.edges]).astype(np.int64)
    return flat, starts


@njit(cache=True)
def _bin(value, edges, lo, hi):
    k = 0
    for j in range(lo, hi):
        if value >= edges[j]:
            k += 1
        else:
            break
    return k


@njit(cache=True)
def _seg_t(px, py, ax, ay, dx, dy, L2):
    if L2 <= 0.0:
        return 0.0
    v = ((px - ax) * dx + (py - ay) * dy) / L2
    m = v if v < 1.0 else 1.0           # Python's min(1.0, v)
    return m if m > 0.0 else 0.0        # max(0.0, m)


@njit(cache=True)
def _clearance(xs, ys, ax, ay, bx, by, cap):
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    best = cap
    for k in range(xs.shape[0]):
        t = _seg_t(xs[k], ys[k], ax, ay, dx, dy, L2)
        d = math.hypot(xs[k] - ax - t * dx, ys[k] - ay - t * dy)
        if d < best:
            best = d
    return best


@njit(cache=True)
def _ahead(xs, ys, gx, gy, width):
    dx, dy = gx - 0.0, gy - 0.0
    L2 = dx * dx + dy * dy
    n = 0
    for k in range(xs.shape[0]):
        x, y = xs[k], ys[k]
        if x * gx + y * gy > 0.0:
            t = _seg_t(x, y, 0.0, 0.0, dx, dy, L2)
            if math.hypot(x - 0.0 - t * dx, y - 0.0 - t * dy) < width:
                n += 1
    return float(n)


@njit(cache=True)
def _nearest(xs, ys, ox, oy, cap):
    best = math.inf
    for k in range(xs.shape[0]):
        d = math.hypot(xs[k] - ox, ys[k] - oy)
        if d < best:
            best = d
    return cap if cap < best else best


@njit(cache=True)
def _state(features, n, edges, starts):
    s = 0
    for f in range(n):
        size = starts[f + 1] - starts[f] + 1
        s = s * size + _bin(features[f], edges, starts[f], starts[f + 1])
    return s


_ARGS = "int64[:, ::1], float64[::1], int64[::1], float64[::1], int64[::1], float64[::1], int64[::1], boolean, int64[::1]"


# Explicit signatures (float32 env observations, float64 ones): compiled (or loaded from numba's disk
# cache) at import, not inside the first decision.
@njit([f"void(float32[::1], {_ARGS})", f"void(float64[::1], {_ARGS})"], cache=True)
def behaviour_states(obs, idx, pass_edges, pass_starts, shot_edges, shot_starts, recv_edges, recv_starts,
                     estimators, out):
    """Write the 9 (or 5) module states of one attacker's observation ``obs`` into ``out`` (int64)."""
    xs = np.empty(_N_POINTS)
    ys = np.empty(_N_POINTS)
    for k in range(_N_POINTS):
        b, d = float(obs[idx[k, 0]]), float(obs[idx[k, 1]])
        xs[k] = d * math.cos(b)
        ys[k] = d * math.sin(b)
    dxs, dys = xs[_DEF:_GOAL], ys[_DEF:_GOAL]
    f = np.empty(5)
    for i in range(N_RECEIVERS):                       # pass_features(sc, i)
        rx, ry = xs[_RECV + i], ys[_RECV + i]
        f[0] = math.hypot(rx, ry)
        f[1] = _clearance(dxs, dys, 0.0, 0.0, rx, ry, MAX_RANGE)
        f[2] = _nearest(dxs, dys, rx, ry, MAX_RANGE)
        f[3] = _nearest(dxs, dys, 0.0, 0.0, MAX_RANGE)
        out[i] = _state(f, 4, pass_edges, pass_starts)
    lx, ly, rx, ry = xs[_LPOST], ys[_LPOST], xs[_RPOST], ys[_RPOST]   # shot_features(sc)
    ox, oy, best_c = 0.5 * (lx + rx), 0.5 * (ly + ry), -1.0
    for k in range(_OPEN_GOAL_POINTS):
        t = (k + 0.5) / _OPEN_GOAL_POINTS
        gx, gy = lx + t * (rx - lx), ly + t * (ry - ly)
        c = _clearance(dxs, dys, 0.0, 0.0, gx, gy, MAX_RANGE)
        if c > best_c:
            ox, oy, best_c = gx, gy, c
    gx, gy = xs[_GOAL], ys[_GOAL]
    f[0] = math.hypot(gx, gy)
    f[1] = _clearance(dxs, dys, 0.0, 0.0, ox, oy, MAX_RANGE)
    f[2] = _ahead(dxs, dys, gx, gy, _AHEAD_WIDTH)
    out[N_RECEIVERS] = _state(f, 3, shot_edges, shot_starts)
    if not estimators:
        return
    rel_x = np.empty(_N_POINTS)
    rel_y = np.empty(_N_POINTS)
    for i in range(N_RECEIVERS):                       # receive_features(sc.seen_from(i))
        px, py = xs[_RECV + i], ys[_RECV + i]
        for k in range(_N_POINTS):
            dx, dy = xs[k] - px, ys[k] - py
            d = math.hypot(dx, dy)
            if d > MAX_RANGE:
                dx, dy = dx * MAX_RANGE / d, dy * MAX_RANGE / d
            rel_x[k], rel_y[k] = dx, dy
        bx, by, gx, gy = rel_x[_BALL], rel_y[_BALL], rel_x[_GOAL], rel_y[_GOAL]
        rdx, rdy = rel_x[_DEF:_GOAL], rel_y[_DEF:_GOAL]
        f[0] = math.hypot(bx, by)
        f[1] = _clearance(rdx, rdy, bx, by, 0.0, 0.0, MAX_RANGE)
        f[2] = _nearest(rdx, rdy, 0.0, 0.0, MAX_RANGE)
        f[3] = math.hypot(gx, gy)
        f[4] = _ahead(rdx, rdy, gx, gy, _AHEAD_WIDTH)
        out[N_RECEIVERS + 1 + i] = _state(f, 5, recv_edges, recv_starts)
