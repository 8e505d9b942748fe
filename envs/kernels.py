"""Compiled (numba) loops of the hot path: the per-robot command limits of `World.step`, the scripted
players' `go_to_gazing`, and the formation searches of `assign_slots` / `mark_pairs`.

As Python these loops cost ~9k instructions per robot per frame (the limits in each robot's own
frame, the gazing drive) and ~50k per replan (each search); a call here costs ~6k (callgrind), most
of it numba's argument dispatch. The expressions keep the Python versions' operation order, and
numba's default (no fastmath) allows no reassociation or fused multiply-add, so results are bit-for-bit
those of the plain-float loops they replace.

Signatures are explicit, so each kernel is compiled (or loaded from numba's on-disk cache) once, at
import, and a call with other array types fails loudly instead of compiling a second version.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

# limits: [max_speed, max_speed², max_accel·dt, (max_accel·dt)², max_turn, max_turn_accel·dt]
_SIGNATURE = "void(float64[::1], float64[:, ::1], float64[:, ::1], float64[::1], float64, float64, float64)"


@njit(_SIGNATURE, cache=True)
def body_velocities(state, commands, out, limits, ball_vx, ball_vy, ball_w):
    """Write next velocities (vx, vy, w) per body into `out`: robots from `commands`, then the ball.

    state: flat pymunk.batch layout, 6 floats per body (angle, x, y, vx, vy, w), robots first.
    commands: (n, 3) desired (xd, yd, wd) per robot in its own frame. The ball's row is given.
    """
    vmax, vmax2, acc, acc2, wmax, wacc = limits[0], limits[1], limits[2], limits[3], limits[4], limits[5]
    n = commands.shape[0]
    for i in range(n):
        j = 6 * i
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
    out[n, 0], out[n, 1], out[n, 2] = ball_vx, ball_vy, ball_w


_GAZE_SIGNATURE = "void(float64[::1], float64[:, ::1], float64[:, ::1], float64, float64, float64, float64, float64)"


@njit(_GAZE_SIGNATURE, cache=True)
def gaze_commands(state, jobs, out, bx, by, vmax, pos_gain, turn_gain):
    """For every row (i, tx, ty) of `jobs`: out[i] = (xd, yd, wd) driving robot i to (tx, ty) at up to
    `vmax`, turning to face the ball at (bx, by) (see `envs.behaviours.go_to_gazing`)."""
    tau, pi = 2.0 * math.pi, math.pi
    for r in range(jobs.shape[0]):
        i = int(jobs[r, 0])
        j = 6 * i
        th, x, y = state[j], state[j + 1], state[j + 2]
        ex, ey = jobs[r, 1] - x, jobs[r, 2] - y
        d = math.sqrt(ex * ex + ey * ey)
        if d > 1e-6:
            k = min(vmax, pos_gain * d) / d
            ex, ey = ex * k, ey * k
        c, sn = math.cos(th), math.sin(th)
        out[i, 0], out[i, 1] = c * ex + sn * ey, -sn * ex + c * ey
        out[i, 2] = turn_gain * ((math.atan2(by - y, bx - x) - th + pi) % tau - pi)


# The formation kernels take `two` = 2.0 at run time: with a literal exponent LLVM turns pow(x, 2.0)
# into x * x, which differs from CPython's `x ** 2` (libm pow) in the last bit for ~0.1 % of x.
@njit("int64(float64[::1], int64, int64[:, ::1], float64)", cache=True)
def best_assignment(xy, k, perms, two):
    """Row of `perms` (maps of k positions onto 4 slots) of least total squared distance, the first on
    ties. xy: the k positions, then the 4 slots, as flat (x, y) pairs (see `formation.assign_slots`)."""
    c = np.empty(4 * k)
    for j in range(k):
        x, y = xy[2 * j], xy[2 * j + 1]
        for m in range(4):
            c[4 * j + m] = (xy[2 * (k + m)] - x) ** two + (xy[2 * (k + m) + 1] - y) ** two
    best, arg = math.inf, 0
    for p in range(perms.shape[0]):
        t = 0.0
        for j in range(k):  # left to right, as the Python sums did (0.0 + x == x for costs >= 0)
            t = c[4 * j + perms[p, j]] if j == 0 else t + c[4 * j + perms[p, j]]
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
