"""Compiled (numba) loops of the hot path, game-independent: the per-robot command limits of
`World.step`, the scripted players' `go_to_gazing`, the formation searches of `assign_slots` /
`mark_pairs` and `formation`'s geometry; the 5-on-4 game's per-frame script is built on them in
`envs.kernels_offense`.

As Python these loops cost ~9k instructions per robot per frame (the limits in each robot's own
frame, the gazing drive) and ~50k per replan (each search); a call here costs ~6k (callgrind), most
of it numba's argument dispatch, hence one call per job and frame rather than one per robot. The
expressions keep the Python versions' operation order, and numba's default (no fastmath) allows no
reassociation or fused multiply-add, so results are bit-for-bit those of the plain-float code they
replace; `math.hypot` is `py_hypot` (CPython's algorithm: libm's hypot, numba's, can differ in the
last bit) and `x ** 2` is `x ** two` with `two` = 2.0 passed at run time (see below).

Signatures are explicit, so each kernel is compiled (or loaded from numba's on-disk cache) once, at
import, and a call with other array types fails loudly instead of compiling a second version.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

# ------------------------------------------------------------------ CPython's math.hypot, bit for bit
# libm's hypot (what numba's math.hypot calls) and CPython's differ in the last bit now and then;
# CPython 3.8+ computes hypot as `vector_norm` (Modules/mathmodule.c): lossless scaling by a power
# of two, exact squares, compensated sums and a differential correction of the square root. This is
# that algorithm for two numbers; the exact squares come from Dekker's product (Veltkamp split),
# which yields the same exact low part as the fma CPython 3.12 uses.
@njit("UniTuple(float64, 2)(float64, float64)", cache=True)
def _dl_mul(x, y):
    t = x * 134217729.0  # 2 ** 27 + 1
    xh = t - (t - x)
    xl = x - xh
    t = y * 134217729.0
    yh = t - (t - y)
    yl = y - yh
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@njit("float64(float64, float64)", cache=True)
def py_hypot(x, y):
    """math.hypot(x, y) exactly as CPython computes it."""
    a, b = abs(x), abs(y)
    mx = a if a > b else b
    if math.isinf(a) or math.isinf(b):
        return math.inf
    if math.isnan(a) or math.isnan(b):
        return math.nan
    if mx == 0.0:
        return mx
    e = math.frexp(mx)[1]
    if e < -1023:
        m = 2.2250738585072014e-308  # DBL_MIN
        return m * py_hypot(a / m, b / m)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (a, b):
        v = v * scale
        hi, lo = _dl_mul(v, v)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _dl_mul(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return h / scale


# limits: [max_accel·dt, (max_accel·dt)², max_turn, max_turn_accel·dt, ball_rolling_decel·dt], then per
#         robot i its own top speed and its square at LIMIT_SPEEDS + 2i, + 2i + 1 (`World._limits`)
LIMIT_SPEEDS = 5


def limits_size(n_robots: int) -> int:
    """Length of `body_velocities`' limits for `n_robots` robots."""
    return LIMIT_SPEEDS + 2 * n_robots


_SIGNATURE = "void(float64[::1], float64[:, ::1], float64[:, ::1], float64[::1], float64, float64, float64)"


@njit(_SIGNATURE, cache=True)
def body_velocities(state, commands, out, limits, ball_vx, ball_vy, ball_w):
    """Write next velocities (vx, vy, w) per body into `out`: robots from `commands`, then the ball.

    state: flat pymunk.batch layout, 6 floats per body (angle, x, y, vx, vy, w), robots first.
    commands: (n, 3) desired (xd, yd, wd) per robot in its own frame. The ball's (vx, vy, w) is its
    velocity now (as `World.s` has it), slowed here by the rolling deceleration.
    """
    acc, acc2, wmax, wacc = limits[0], limits[1], limits[2], limits[3]
    n = commands.shape[0]
    for i in range(n):
        j = 6 * i
        vmax, vmax2 = limits[LIMIT_SPEEDS + 2 * i], limits[LIMIT_SPEEDS + 2 * i + 1]
        th, cvx, cvy, cw = state[j], state[j + 3], state[j + 4], state[j + 5]
        xd, yd, wd = commands[i, 0], commands[i, 1], commands[i, 2]
        sp2 = xd * xd + yd * yd
        if sp2 > vmax2:
            f = vmax / math.sqrt(sp2)
            xd, yd = xd * f, yd * f
        c, si = math.cos(th), math.sin(th)
        dvx, dvy = c * xd - si * yd - cvx, si * xd + c * yd - cvy
        dv2 = dvx * dvx + dvy * dvy
        if dv2 > acc2:
            f = acc / math.sqrt(dv2)
            dvx, dvy = dvx * f, dvy * f
        wd = (wmax if wd > wmax else -wmax if wd < -wmax else wd) - cw
        wd = wacc if wd > wacc else -wacc if wd < -wacc else wd
        out[i, 0], out[i, 1], out[i, 2] = cvx + dvx, cvy + dvy, cw + wd
    bs = py_hypot(ball_vx, ball_vy)  # constant rolling deceleration until the ball stops
    k = 0.0
    if bs > 1e-9:
        k = bs - limits[4]
        k = (k if k > 0.0 else 0.0) / bs
    out[n, 0], out[n, 1], out[n, 2] = ball_vx * k, ball_vy * k, ball_w * 0.9


# The formation kernels take `two` = 2.0 at run time: with a literal exponent LLVM turns pow(x, 2.0)
# into x * x, which differs from CPython's `x ** 2` (libm pow) in the last bit for ~0.1 % of x.
@njit("int64(float64[::1], int64, int64[:, :, ::1], int64[::1], float64)", cache=True)
def best_assignment(xy, k, perms, nperms, two):
    """Row p of perms[k, :nperms[k], :k] (maps of k positions onto 4 slots, `formation.PERM_TABLE`) of
    least total squared distance, the first on ties. xy: the k positions, then the 4 slots, as flat
    (x, y) pairs (see `formation.assign_slots`)."""
    c = np.empty(4 * k)
    for j in range(k):
        x, y = xy[2 * j], xy[2 * j + 1]
        for m in range(4):
            c[4 * j + m] = (xy[2 * (k + m)] - x) ** two + (xy[2 * (k + m) + 1] - y) ** two
    best, arg = math.inf, 0
    for p in range(nperms[k]):
        t = 0.0
        for j in range(k):  # left to right, as the Python sums did (0.0 + x == x for costs >= 0)
            t = c[4 * j + perms[k, p, j]] if j == 0 else t + c[4 * j + perms[k, p, j]]
        if t < best:
            best, arg = t, p
    return arg


@njit("void(float64[::1], int64, int64, float64, int64[::1])", cache=True)
def nearest_pairs(xy, nd, nr, two, out):
    """out[d] = receiver defender d blocks, nearest pairs first (see `formation.mark_pairs`).
    xy: nd defenders, then nr receivers, as flat (x, y) pairs."""
    m = nd * nr
    key = np.empty(m)
    order = np.empty(m, np.int64)
    for d in range(nd):
        x, y = xy[2 * d], xy[2 * d + 1]
        for r in range(nr):
            key[d * nr + r] = (x - xy[2 * (nd + r)]) ** two + (y - xy[2 * (nd + r) + 1]) ** two
    for a in range(m):  # stable insertion sort: equal distances keep (d, r) order, as tuples sort
        b = a
        while b > 0 and key[order[b - 1]] > key[a]:
            order[b] = order[b - 1]
            b -= 1
        order[b] = a
    taken = np.zeros(nr, np.bool_)
    out[:] = -1
    for q in range(m):
        d, r = order[q] // nr, order[q] % nr
        if out[d] < 0 and not taken[r]:
            out[d] = r
            taken[r] = True
    for q in range(m):
        d = order[q] // nr
        if out[d] < 0:
            out[d] = order[q] % nr


# ------------------------------------------------------------------ the 5-on-4 game's scripted players
@njit("float64(float64)", cache=True)
def _wrap(a):
    """`behaviours._wrap`: Python's float modulo (numba keeps its sign rules)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit("void(float64[::1], float64[:, ::1], int64, float64, float64, float64, float64, float64, float64)",
      cache=True)
def _go_to(state, out, i, tx, ty, face, vmax, pos_gain, turn_gain):
    """`behaviours.go_to`: out[i] = (xd, yd, wd) driving robot i to (tx, ty), turning to `face`."""
    j = 6 * i
    th, x, y = state[j], state[j + 1], state[j + 2]
    ex, ey = tx - x, ty - y
    dist = py_hypot(ex, ey)
    v = pos_gain * dist
    if not v < vmax:  # min(vmax, v): the first of equals
        v = vmax
    if dist > 1e-6:
        ex, ey = ex / dist * v, ey / dist * v
    c, s = math.cos(th), math.sin(th)
    out[i, 0], out[i, 1], out[i, 2] = c * ex + s * ey, -s * ex + c * ey, turn_gain * _wrap(face - th)


@njit("void(float64[::1], float64[:, ::1], int64, float64, float64, float64, float64, float64, float64, float64)",
      cache=True)
def _gaze(state, out, i, tx, ty, bx, by, vmax, pos_gain, turn_gain):
    """One row of `gaze_commands`."""
    j = 6 * i
    th, x, y = state[j], state[j + 1], state[j + 2]
    ex, ey = tx - x, ty - y
    d = math.sqrt(ex * ex + ey * ey)
    if d > 1e-6:
        k = min(vmax, pos_gain * d) / d
        ex, ey = ex * k, ey * k
    c, sn = math.cos(th), math.sin(th)
    out[i, 0], out[i, 1] = c * ex + sn * ey, -sn * ex + c * ey
    out[i, 2] = turn_gain * ((math.atan2(by - y, bx - x) - th + math.pi) % (2.0 * math.pi) - math.pi)


_GAZE_SIGNATURE = ("void(float64[::1], float64[:, ::1], float64[:, ::1], float64, float64, float64[::1], float64, "
                   "float64)")


@njit(_GAZE_SIGNATURE, cache=True)
def gaze_commands(state, jobs, out, bx, by, speeds, pos_gain, turn_gain):
    """For every row (i, tx, ty) of `jobs`: out[i] = (xd, yd, wd) driving robot i to (tx, ty) at up to
    its speed `speeds[i]`, turning to face the ball at (bx, by) (see `envs.behaviours.go_to_gazing`)."""
    for r in range(jobs.shape[0]):
        i = int(jobs[r, 0])
        _gaze(state, out, i, jobs[r, 1], jobs[r, 2], bx, by, speeds[i], pos_gain, turn_gain)


@njit("UniTuple(float64, 2)(float64, float64, float64, float64, float64, float64, float64)", cache=True)
def around_area(x, y, tx, ty, x_in, y_in, margin):
    """`formation.around_area`."""
    crosses = False
    if (x - x_in) * (tx - x_in) < 0.0:
        crosses = abs(y + (x_in - x) / (tx - x) * (ty - y)) < y_in
    if not crosses:
        for edge in (y_in, -y_in):
            if (y - edge) * (ty - edge) < 0.0 and x + (edge - y) / (ty - y) * (tx - x) > x_in:
                crosses = True
                break
    if not crosses:
        return tx, ty
    side = math.copysign(1.0, y if x >= x_in else ty)
    return x_in - margin, side * (y_in + margin)


@njit("UniTuple(float64, 2)(float64, float64, float64, float64, float64, float64, float64)", cache=True)
def _detour(x, y, tx, ty, cx, cy, clearance):
    """`formation.detour`."""
    ox, oy = x - cx, y - cy
    d = py_hypot(ox, oy)
    if d < clearance:
        if d < 1e-9:
            return cx + clearance, cy
        return cx + ox / d * clearance * 1.2, cy + oy / d * clearance * 1.2
    dx, dy = tx - x, ty - y
    l2 = dx * dx + dy * dy
    t = -(ox * dx + oy * dy) / l2 if l2 > 1e-12 else 0.0
    if t <= 0.0 or t >= 1.0:
        return tx, ty
    qx, qy = ox + t * dx, oy + t * dy
    q = py_hypot(qx, qy)
    if q >= clearance:
        return tx, ty
    if q < 1e-9:
        qx, qy, q = -dy, dx, math.sqrt(l2)
    return cx + qx / q * clearance * 1.2, cy + qy / q * clearance * 1.2
