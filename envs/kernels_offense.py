"""The 5-on-4 game's per-frame script, compiled (numba): the passer's macro action (`passer_command`),
every other robot's command (`offense_commands`), the replan (`offense_plan`), the nine observations
(`offense_observations`), and `offense_frame`, one call per frame that fuses the first two with the
velocity limits of `World.step`. Built on the game-independent kernels of `envs.kernels` (whose
docstring says how bit-identity with the Python is kept: operation order, `py_hypot`, `x ** two`).

`offense_frame` calls `passer_command`, `offense_commands` and `kernels.body_velocities` in the order
the Python glue called them, so the results are theirs.

numba's dispatch costs per argument, an array more than a scalar, so the game's own arrays
travel packed in two, and with them the scalars that change only at a decision, a kick or a replan:
`ints` = modes (9) | pass-and-go frames (5) | marks (3 × 2) | passer, macro kind, receiver, catcher,
idle ball mode, interceptor; `floats` = formation slots (5 × 2) | `offense_commands` constants
(K_N) | `World` limits (`kernels.limits_size`) | the macro's target (x, y) | the interception point (x, y). The game keeps
views of the parts and writes the scalars when they change.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from envs.kernels import (_detour, _gaze, _go_to, _wrap, around_area, best_assignment, body_velocities,
                          limits_size, nearest_pairs, py_hypot)


# consts of `offense_commands` and `passer_command` (see `Offense5on4Env.__init__`); K_VMAX is the
# offence's top speed, K_VMAX_DEF the defence's; K_SHOT_RULE 0 shoots when pressed, 1 on a clear line
(K_VMAX, K_POS_GAIN, K_TURN_GAIN, K_GX, K_STOP, K_GAP, K_X_IN, K_Y_IN, K_DEPTH_PAD, K_HALF_LENGTH,
 K_PAD, K_REACH, K_HOLDING, K_KICK_SPEED, K_PASS_LEAD, K_SHOOT_DISTANCE, K_SHOT_RANGE, K_PRESS2, K_VMAX_DEF,
 K_DRIBBLE, K_SHOT_RULE, K_CLEAR_GAP, K_GOAL_HALF, K_N) = range(24)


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
        _gaze(state, out, d, tx, ty, bx, by, k[K_VMAX_DEF], pg, tg)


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
    (Stores to a float32 array from here left pymunk's cpSpaceStep slower for the rest of the
    process; numpy's conversion does not.) Ball (bx, by) as `World.s`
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


@njit("float64(float64[::1], int64, float64, float64)", cache=True)
def open_goal_gap(state, i, gx, half_goal):
    """`formation.open_goal_gap` for robot i's shot at the goal line x = gx (mouth half-width
    `half_goal`), every other robot a blocker: the largest clearance of a shot line."""
    x, y = state[6 * i + 1], state[6 * i + 2]
    half = half_goal - 0.25
    best_gap = -1.0
    for m in range(5):
        gy = -half + 2.0 * half * m / 4
        dx, dy = gx - x, gy - y
        n2 = dx * dx + dy * dy
        if n2 == 0.0:
            n2 = 1.0
        gap = math.inf
        for j in range(9):
            if j == i:
                continue
            bx, by = state[6 * j + 1], state[6 * j + 2]
            t = ((bx - x) * dx + (by - y) * dy) / n2
            if 0.0 > t:  # min(max(t, 0.0), 1.0) as Python picks among equals
                t = 0.0
            if 1.0 < t:
                t = 1.0
            d = py_hypot(x + t * dx - bx, y + t * dy - by)
            if d < gap:
                gap = d
        if gap > best_gap + 1e-9:
            best_gap = gap
    return best_gap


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
        shoot = False
        if dist < k[K_SHOT_RANGE]:
            if k[K_SHOT_RULE] == 0.0:  # pressed: a defender this close
                for d in range(5, 9):
                    if (state[6 * d + 1] - x) ** two + (state[6 * d + 2] - y) ** two < k[K_PRESS2]:
                        shoot = True
                        break
            else:  # a clear line to the mouth
                shoot = open_goal_gap(state, i, k[K_GX], k[K_GOAL_HALF]) >= k[K_CLEAR_GAP]
        if dist < k[K_SHOOT_DISTANCE] or shoot:
            return -1
        # behaviours.dribble_to
        if in_region or last_touch and py_hypot(bx - x, by - y) < k[K_HOLDING]:
            _go_to(state, out, i, tx, ty, math.atan2(ty - y, tx - x), k[K_DRIBBLE] * k[K_VMAX], k[K_POS_GAIN],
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


N_ROBOTS, N_OFF = 9, 5
INT_MODES, INT_GO, INT_MARKS = 0, N_ROBOTS, N_ROBOTS + N_OFF
INT_PASSER = INT_MARKS + 6
INT_KIND, INT_R, INT_CATCHER, INT_IDLE, INT_ICPT = INT_PASSER + 1, INT_PASSER + 2, INT_PASSER + 3, INT_PASSER + 4, \
    INT_PASSER + 5
INT_N = INT_PASSER + 6
FLOAT_SLOTS, FLOAT_K, FLOAT_LIMITS = 0, 2 * N_OFF, 2 * N_OFF + K_N
FLOAT_AIM = FLOAT_LIMITS + limits_size(N_ROBOTS)
FLOAT_ICPT = FLOAT_AIM + 2
FLOAT_N = FLOAT_ICPT + 2


@njit("int64(float64[::1], float64[:, ::1], float64[:, ::1], int64[::1], float64[::1], boolean, boolean, int64, "
      "boolean, float64, float64, float64, float64, float64, float64)", cache=True)
def offense_frame(state, cmd, vel, ints, floats, in_region, last_touch, frame, ban, bx, by, bvx, bvy, bw, two):
    """This frame's commands (`cmd`), ball modes (`ints`' first 9) and next body velocities (`vel`);
    returns -1, with only the passer's row possibly written, when its dribble (kind 1) turns into a
    shot (the caller aims and calls again with kind 2), else 0."""
    modes = ints[INT_MODES:INT_GO]
    passer = ints[INT_PASSER]
    k = floats[FLOAT_K:FLOAT_LIMITS]
    if passer >= 0:
        kind = ints[INT_KIND]
        macro = kind == 1  # only the dribble reads the device's state
        mode = passer_command(state, cmd, k, passer, kind, ints[INT_R], floats[FLOAT_AIM], floats[FLOAT_AIM + 1], bx,
                              by, in_region and macro, last_touch and macro, two)
        if mode < 0:
            return -1
        modes[passer] = mode
    offense_commands(state, cmd, modes, floats[FLOAT_SLOTS:FLOAT_K].reshape((N_OFF, 2)), ints[INT_GO:INT_MARKS],
                     ints[INT_MARKS:INT_PASSER].reshape((3, 2)), k, passer, ints[INT_CATCHER], ints[INT_IDLE], frame,
                     ban, ints[INT_ICPT], floats[FLOAT_ICPT], floats[FLOAT_ICPT + 1], bx, by, bvx, bvy)
    body_velocities(state, cmd, vel, floats[FLOAT_LIMITS:FLOAT_AIM], bvx, bvy, bw)
    return 0
