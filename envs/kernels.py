"""Compiled (numba) loops of the hot path: the per-robot command limits of `World.step`, the scripted
players' `go_to_gazing`, the formation searches of `assign_slots` / `mark_pairs`, and for the 5-on-4
game the whole of each per-frame script: the passer's macro action (`passer_command`), every other
robot's command (`offense_commands`), the replan (`offense_plan`) and the nine observations
(`offense_observations`).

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


# limits: [max_speed, max_speed², max_accel·dt, (max_accel·dt)², max_turn, max_turn_accel·dt,
#          ball_rolling_decel·dt]
_SIGNATURE = "void(float64[::1], float64[:, ::1], float64[:, ::1], float64[::1], float64, float64, float64)"


@njit(_SIGNATURE, cache=True)
def body_velocities(state, commands, out, limits, ball_vx, ball_vy, ball_w):
    """Write next velocities (vx, vy, w) per body into `out`: robots from `commands`, then the ball.

    state: flat pymunk.batch layout, 6 floats per body (angle, x, y, vx, vy, w), robots first.
    commands: (n, 3) desired (xd, yd, wd) per robot in its own frame. The ball's (vx, vy, w) is its
    velocity now (as `World.s` has it), slowed here by the rolling deceleration.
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
    bs = py_hypot(ball_vx, ball_vy)  # constant rolling deceleration until the ball stops
    k = 0.0
    if bs > 1e-9:
        k = bs - limits[6]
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


_GAZE_SIGNATURE = "void(float64[::1], float64[:, ::1], float64[:, ::1], float64, float64, float64, float64, float64)"


@njit(_GAZE_SIGNATURE, cache=True)
def gaze_commands(state, jobs, out, bx, by, vmax, pos_gain, turn_gain):
    """For every row (i, tx, ty) of `jobs`: out[i] = (xd, yd, wd) driving robot i to (tx, ty) at up to
    `vmax`, turning to face the ball at (bx, by) (see `envs.behaviours.go_to_gazing`)."""
    for r in range(jobs.shape[0]):
        _gaze(state, out, int(jobs[r, 0]), jobs[r, 1], jobs[r, 2], bx, by, vmax, pos_gain, turn_gain)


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


# consts of `offense_commands` (see `Offense5on4Env.__init__`)
(K_VMAX, K_POS_GAIN, K_TURN_GAIN, K_GX, K_STOP, K_GAP, K_X_IN, K_Y_IN, K_DEPTH_PAD, K_HALF_LENGTH,
 K_PAD, K_REACH, K_HOLDING, K_KICK_SPEED, K_PASS_LEAD, K_SHOOT_DISTANCE, K_SHOT_RANGE, K_PRESS2, K_N) = range(19)


@njit("void(float64[::1], float64[:, ::1], int64[::1], float64[:, ::1], int64[::1], int64[:, ::1], float64[::1], "
      "int64, int64, int64, int64, boolean, int64, float64, float64, float64, float64, float64, float64)", cache=True)
def offense_commands(state, out, modes, slots, go_until, marks, k, passer, catcher, idle_mode, frame, ban,
                     icpt, icpt_x, icpt_y, bx, by, bvx, bvy):
    """The 5-on-4 game's scripted commands (`Offense5on4Env._control`) for robots 0..4 but the passer
    and for the defence 5..8: pass-and-go, receive, formation slots gazing at the ball, interceptor and
    blockers (with the penalty-area ban). Writes out[i] and, for the offence, modes[i] (0 free, 2 hold).
    Ball (bx, by, bvx, bvy) as `World.s` has it (after a hold's move)."""
    vmax, pg, tg, gx = k[K_VMAX], k[K_POS_GAIN], k[K_TURN_GAIN], k[K_GX]
    for i in range(5):
        if i == passer:
            continue
        j = 6 * i
        x, y = state[j + 1], state[j + 2]
        if go_until[i] > frame:  # behaviours.pass_and_go(world, i, gx, 0.0)
            stop = k[K_STOP]
            d = py_hypot(gx - x, 0.0 - y)
            if d > stop:
                f = (d - stop) / d
                tx, ty = x + (gx - x) * f, y + (0.0 - y) * f
            else:
                tx, ty = x, y
            _go_to(state, out, i, tx, ty, math.atan2(by - y, bx - x), vmax, pg, tg)
            modes[i] = 0
        elif i == catcher:  # behaviours.receive(world, i, *slot)
            speed = py_hypot(bvx, bvy)
            face = math.atan2(by - y, bx - x)
            tx, ty = slots[i, 0], slots[i, 1]
            if speed > 0.3:
                ux, uy = bvx / speed, bvy / speed
                along = (x - bx) * ux + (y - by) * uy
                if along > 0.0:
                    tx, ty = bx + ux * along, by + uy * along
            _go_to(state, out, i, tx, ty, face, vmax, pg, tg)
            modes[i] = 2
        else:
            _gaze(state, out, i, slots[i, 0], slots[i, 1], bx, by, vmax, pg, tg)
            modes[i] = idle_mode
    x_in, y_in = k[K_X_IN], k[K_Y_IN]
    for r in range(marks.shape[0] + 1):
        if r == 0:
            d, tx, ty = icpt, icpt_x, icpt_y
        else:  # formation.block_point(receiver, (gx, 0.0), gap)
            d, o = marks[r - 1, 0], marks[r - 1, 1]
            ox, oy = state[6 * o + 1], state[6 * o + 2]
            dx, dy = gx - ox, 0.0 - oy
            n = py_hypot(dx, dy)
            if n == 0.0:
                n = 1.0
            tx, ty = ox + dx / n * k[K_GAP], oy + dy / n * k[K_GAP]
        if ban:
            if tx >= x_in and -y_in <= ty <= y_in:  # field.push_out_of_penalty_area(tx, ty, 1, pad)
                depth = k[K_HALF_LENGTH] - tx
                if -k[K_PAD] <= depth <= k[K_DEPTH_PAD] and abs(ty) <= y_in:
                    edge_y = math.copysign(y_in, ty if ty != 0.0 else 1.0)
                    if abs(tx - x_in) <= abs(ty - edge_y):
                        tx = x_in
                    else:
                        ty = edge_y
            x, y = state[6 * d + 1], state[6 * d + 2]
            if x >= x_in - 1.0 or tx >= x_in - 1.0:  # near the area: do not cut through it
                tx, ty = around_area(x, y, tx, ty, x_in, y_in, 0.1)
        _gaze(state, out, d, tx, ty, bx, by, vmax, pg, tg)


# ------------------------------------------------------------------ the 5-on-4 game's observations
# consts of `offense_observations` (see `Offense5on4Env.__init__`)
(O_NORMAL_RANGE, O_HALF_HFOV, O_HALF_VFOV, O_PITCH, O_HEIGHT, O_OMNI_RANGE, O_HX, O_GW, O_REACH, O_N) = range(10)


@njit("int64(float64[::1], float64[::1], int64)", cache=True)
def _normal(k, o, r):
    """`NormalCamera.project` of the ball (o[3], o[4]) from pose (o[0], o[1], o[2]): (visible, u, v) in o[r:]."""
    dx, dy = o[3] - o[0], o[4] - o[1]
    c, s = math.cos(o[2]), math.sin(o[2])
    fwd, left = c * dx + s * dy, -s * dx + c * dy
    o[r], o[r + 1], o[r + 2] = 0.0, 0.0, 0.0
    if fwd <= 1e-3 or py_hypot(fwd, left) > k[O_NORMAL_RANGE]:
        return r + 3
    u = math.atan2(left, fwd) / k[O_HALF_HFOV]
    v = (k[O_PITCH] - math.atan2(k[O_HEIGHT], fwd)) / k[O_HALF_VFOV]
    if abs(u) > 1.0 or abs(v) > 1.0:
        return r + 3
    o[r], o[r + 1], o[r + 2] = 1.0, u, v
    return r + 3


@njit("int64(float64[::1], float64[::1], int64, float64, float64)", cache=True)
def _omni(k, o, r, tx, ty):
    """`OmniCamera.measure` of (tx, ty) from pose (o[0], o[1], o[2]): (bearing, distance) in o[r:]."""
    dx, dy = tx - o[0], ty - o[1]
    a = np.fmod(math.atan2(dy, dx) - o[2] + math.pi, 2.0 * math.pi)  # sensors.wrap_angle (fmod is exact)
    if a <= 0.0:
        a += 2.0 * math.pi
    d = py_hypot(dx, dy)
    o[r], o[r + 1] = a - math.pi, d if not k[O_OMNI_RANGE] < d else k[O_OMNI_RANGE]
    return r + 2


@njit("void(float64[::1], int64[::1], int64, int64, float64, float64, float64)", cache=True)
def _nearest_first(state, idx, lo, hi, x, y, two):
    """Sort idx[lo:hi] (body indices, ascending) by squared distance from (x, y), ties to the lower index."""
    for a in range(lo + 1, hi):
        j = idx[a]
        key = (state[6 * j + 1] - x) ** two + (state[6 * j + 2] - y) ** two
        b = a
        while b > lo:
            m = idx[b - 1]
            if not (state[6 * m + 1] - x) ** two + (state[6 * m + 2] - y) ** two > key:
                break
            idx[b] = m
            b -= 1
        idx[b] = j


@njit("void(float64[::1], float64[:, ::1], int64[:, ::1], float64[::1], float64[::1], float64, float64, int64, "
      "int64, boolean, float64, float64, float64)", cache=True)
def offense_observations(state, out, orders, cooldown, k, bx, by, decider, interceptor, live, ban, time_left, two):
    """Noise-free observations of the 5-on-4 game's nine agents (`Offense5on4Env._observe`), row i for
    body i (offence 36 entries, defence 31), as float64: the caller rounds them to float32 with numpy.
    (Stores to a float32 array from here left pymunk's cpSpaceStep ~3x slower for the rest of the
    process, measured on this machine's CPU; numpy's conversion does not.) Ball (bx, by) as `World.s`
    has it."""
    o = np.empty(40)  # pose, ball, then the entries as float64
    idx = np.empty(9, np.int64)
    hx, gw = k[O_HX], k[O_GW]
    for i in range(9):
        j = 6 * i
        th, x, y = state[j], state[j + 1], state[j + 2]
        o[0], o[1], o[2], o[3], o[4] = x, y, th, bx, by
        r = 5
        if i < 5:
            o[r] = 1.0 if i == decider and live else 0.0
            r = _omni(k, o, _normal(k, o, r + 1), bx, by)
            for m in range(4):
                idx[m] = orders[i, m]
            for m in range(4):
                idx[4 + m] = 5 + m
            _nearest_first(state, idx, 4, 8, x, y, two)
            for m in range(8):
                r = _omni(k, o, r, state[6 * idx[m] + 1], state[6 * idx[m] + 2])
            r = _omni(k, o, r, hx, 0.0)
            r = _omni(k, o, r, hx, gw)
            r = _omni(k, o, r, hx, -gw)
            r = _omni(k, o, r, -hx, 0.0)
        else:
            o[r] = 1.0 if i == interceptor else 0.0
            r = _omni(k, o, _normal(k, o, r + 1), bx, by)
            idx[0] = decider
            n = 1
            for m in range(5):
                if m != decider:
                    idx[n] = m
                    n += 1
            for m in range(5, 9):
                if m != i:
                    idx[n] = m
                    n += 1
            _nearest_first(state, idx, 1, 5, x, y, two)
            _nearest_first(state, idx, 5, 8, x, y, two)
            for m in range(8):
                r = _omni(k, o, r, state[6 * idx[m] + 1], state[6 * idx[m] + 2])
            r = _omni(k, o, r, hx, 0.0)
            r = _omni(k, o, r, -hx, 0.0)
        vx, vy, spin = state[j + 3], state[j + 4], state[j + 5]
        c, sn = math.cos(th), math.sin(th)
        o[r], o[r + 1], o[r + 2] = c * vx + sn * vy, -sn * vx + c * vy, spin
        r += 3
        if i < 5:  # behaviours.has_ball, the kicker's charge
            dx, dy = bx - x, by - y
            d2 = dx * dx + dy * dy
            reach = k[O_REACH]
            o[r] = 1.0 if d2 < reach * reach and math.cos(th) * dx + math.sin(th) * dy > 0.8 * math.sqrt(d2) else 0.0
            o[r + 1] = 1.0 if cooldown[i] <= 0.0 else 0.0
            r += 2
        else:
            o[r] = ban
            r += 1
        o[r] = time_left
        for m in range(5, r + 1):
            out[i, m - 5] = o[m]


# ------------------------------------------------------------------ the 5-on-4 game's replan
# consts of `offense_plan` (see `Offense5on4Env.__init__`)
(P_SHIFT, P_HL, P_HW, P_MX, P_MY, P_DECEL, P_VMAX, P_RADIUS, P_N) = range(9)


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


@njit("int64(float64[::1], float64[:, ::1], int64[:, ::1], float64[::1], int64[::1], int64[:, :, ::1], int64[::1], "
      "float64[::1], int64, int64, float64, float64, float64, float64, float64)", cache=True)
def offense_plan(state, slot, marks, icpt_xy, go_until, perms, nperms, k, passer, frame, bx, by, bvx, bvy, two):
    """The 5-on-4 game's replan (`Offense5on4Env._plan`): formation slots (rectangle corners by least
    squared travel, detours round the held ball, the chaser of a free ball), the interceptor (returned)
    and its interception point (`behaviours.intercept_point`, into icpt_xy), the blockers' pairs."""
    # formation.rectangle_slots
    hl, hw, mx, my = k[P_HL], k[P_HW], k[P_MX], k[P_MY]
    cx, cy = bx + k[P_SHIFT], by
    if -mx > cx:
        cx = -mx
    if mx < cx:
        cx = mx
    if -my > cy:
        cy = -my
    if my < cy:
        cy = my
    xy = np.empty(2 * (5 + 4))
    members = np.empty(5, np.int64)
    n = 0
    for i in range(5):
        slot[i, 0], slot[i, 1] = state[6 * i + 1], state[6 * i + 2]  # non-members stay put
        if i != passer and go_until[i] <= frame:
            members[n] = i
            n += 1
    if n > 4:  # no passer and nobody running: the nearest one goes for the ball
        best, chaser = math.inf, 0
        for q in range(n):
            i = members[q]
            d2 = (state[6 * i + 1] - bx) ** two + (state[6 * i + 2] - by) ** two
            if d2 < best:
                best, chaser = d2, q
        slot[members[chaser], 0], slot[members[chaser], 1] = bx, by
        for q in range(chaser, n - 1):
            members[q] = members[q + 1]
        n -= 1
    for q in range(n):
        xy[2 * q], xy[2 * q + 1] = state[6 * members[q] + 1], state[6 * members[q] + 2]
    sx = (cx + hl, cx + hl, cx - hl, cx - hl)
    sy = (cy + hw, cy - hw, cy + hw, cy - hw)
    for m in range(4):
        xy[2 * (n + m)], xy[2 * (n + m) + 1] = sx[m], sy[m]
    arg = best_assignment(xy, n, perms, nperms, two)
    for j in range(n):
        i, m = members[j], perms[n, arg, j]
        if passer < 0:
            slot[i, 0], slot[i, 1] = sx[m], sy[m]
        else:
            slot[i, 0], slot[i, 1] = _detour(state[6 * i + 1], state[6 * i + 2], sx[m], sy[m], bx, by, 1.0)
    # the interceptor: the defender nearest to the passer (to the ball when none)
    if passer >= 0:
        rx, ry = state[6 * passer + 1], state[6 * passer + 2]
    else:
        rx, ry = bx, by
    best, icpt = math.inf, 5
    for d in range(5, 9):
        d2 = (state[6 * d + 1] - rx) ** two + (state[6 * d + 2] - ry) ** two
        if d2 < best:
            best, icpt = d2, d
    # behaviours.intercept_point(world, icpt)
    x, y = state[6 * icpt + 1], state[6 * icpt + 2]
    speed = py_hypot(bvx, bvy)
    if speed <= 0.3:
        icpt_xy[0], icpt_xy[1] = bx, by
    else:
        horizon, tol = 3.0, 0.02
        ux, uy = bvx / speed, bvy / speed
        decel, vmax, r = k[P_DECEL], k[P_VMAX], k[P_RADIUS]
        t_stop = speed / decel
        t = 0.0
        while True:
            tr = t_stop if t_stop < t else t
            s = speed * tr - 0.5 * decel * tr * tr
            px, py = bx + ux * s, by + uy * s
            gap = py_hypot(px - x, py - y) - r - vmax * t
            if gap <= 0.0 or t >= horizon:
                icpt_xy[0], icpt_xy[1] = px, py
                break
            rest = speed - decel * tr
            step = gap / (vmax + (rest if rest > 0.0 else 0.0))
            t = t + (step if step > tol else tol)
            if not t < horizon:
                t = horizon
    # formation.mark_pairs(blockers, receivers)
    nd, nr = 0, 0
    pxy = np.empty(2 * (3 + 5))
    blockers = np.empty(3, np.int64)
    receivers = np.empty(5, np.int64)
    for d in range(5, 9):
        if d != icpt:
            blockers[nd] = d
            pxy[2 * nd], pxy[2 * nd + 1] = state[6 * d + 1], state[6 * d + 2]
            nd += 1
    for i in range(5):
        if i != passer:
            receivers[nr] = i
            pxy[2 * (3 + nr)], pxy[2 * (3 + nr) + 1] = state[6 * i + 1], state[6 * i + 2]
            nr += 1
    pairs = np.empty(3, np.int64)
    nearest_pairs(pxy, nd, nr, two, pairs)  # receivers from pxy[6]: nd is 3
    for q in range(3):
        marks[q, 0], marks[q, 1] = blockers[q], receivers[pairs[q]]
    return icpt


@njit("int64(float64[::1], float64[:, ::1], float64[::1], int64, float64, float64, float64, float64, int64)",
      cache=True)
def _approach_and_kick(state, out, k, i, tx, ty, bx, by, ball_mode):
    """`behaviours.approach_and_kick`: out[i], returns the ball mode."""
    vmax, pg, tg = k[K_VMAX], k[K_POS_GAIN], k[K_TURN_GAIN]
    th, x, y = state[6 * i], state[6 * i + 1], state[6 * i + 2]
    aim = math.atan2(ty - by, tx - bx)
    ux, uy = math.cos(aim), math.sin(aim)
    rx, ry = x - bx, y - by
    along, lateral = rx * ux + ry * uy, -rx * uy + ry * ux
    reach = k[K_REACH]
    if along < -reach * 0.8 and abs(lateral) < 0.08 and abs(_wrap(aim - th)) < 0.15:  # lined up
        _go_to(state, out, i, bx + ux * 0.3, by + uy * 0.3, aim, vmax, pg, tg)
        return ball_mode
    stage = reach + 0.25
    if along > -reach or abs(lateral) > 0.3:
        phi = math.atan2(ry, rx)
        side = 1.0 if _wrap(phi - (aim + math.pi)) < 0 else -1.0
        step = abs(_wrap(phi - (aim + math.pi)))
        if not step < 0.9:
            step = 0.9
        phi2 = phi + side * step
        _go_to(state, out, i, bx + stage * math.cos(phi2), by + stage * math.sin(phi2), math.atan2(by - y, bx - x),
               vmax, pg, tg)
        return 0
    _go_to(state, out, i, bx - ux * (reach + 0.05), by - uy * (reach + 0.05), aim, 0.8, pg, tg)
    return 0


@njit("int64(float64[::1], float64[:, ::1], float64[::1], int64, int64, int64, float64, float64, float64, float64, "
      "boolean, boolean, float64)", cache=True)
def passer_command(state, out, k, i, kind, r, tx, ty, bx, by, in_region, last_touch, two):
    """The 5-on-4 passer's macro action, one frame (`Offense5on4Env._macro`): out[i], returns the ball
    mode. kind 0: pass to robot r (led by its velocity); 1: dribble toward (tx, ty), or -1 (nothing
    written) when it is time to shoot; 2: `turn_and_kick` toward (tx, ty). in_region: the ball is in
    robot i's kick region; last_touch: robot i touched it last."""
    th, x, y = state[6 * i], state[6 * i + 1], state[6 * i + 2]
    if kind == 0:
        rx, ry = state[6 * r + 1], state[6 * r + 2]
        lead = k[K_PASS_LEAD] * py_hypot(rx - x, ry - y) / k[K_KICK_SPEED]
        tx, ty = rx + state[6 * r + 3] * lead, ry + state[6 * r + 4] * lead
    elif kind == 1:
        dist = py_hypot(tx - x, y)
        pressed = False
        if dist < k[K_SHOT_RANGE]:
            for d in range(5, 9):
                if (state[6 * d + 1] - x) ** two + (state[6 * d + 2] - y) ** two < k[K_PRESS2]:
                    pressed = True
                    break
        if dist < k[K_SHOOT_DISTANCE] or pressed:
            return -1
        # behaviours.dribble_to
        if in_region or last_touch and py_hypot(bx - x, by - y) < k[K_HOLDING]:
            _go_to(state, out, i, tx, ty, math.atan2(ty - y, tx - x), 0.9 * k[K_VMAX], k[K_POS_GAIN],
                   k[K_TURN_GAIN])
            return 2
        return _approach_and_kick(state, out, k, i, tx, ty, bx, by, 2)
    # behaviours.turn_and_kick (has_ball first)
    dx, dy = bx - x, by - y
    d2 = dx * dx + dy * dy
    reach = k[K_HOLDING]
    if not (d2 < reach * reach and math.cos(th) * dx + math.sin(th) * dy > 0.8 * math.sqrt(d2)):
        return _approach_and_kick(state, out, k, i, tx, ty, bx, by, 1)
    aim = math.atan2(ty - y, tx - x)
    mode = 1 if abs(_wrap(aim - th)) < 0.08 else 2
    _go_to(state, out, i, x, y, aim, k[K_VMAX], k[K_POS_GAIN], k[K_TURN_GAIN])
    return mode
