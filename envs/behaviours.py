"""Closed-loop behaviours of MSL robots, used as macro actions and to script non-learning players.

Every behaviour reads the world (`World` positions, headings, velocities) and returns a command
`(xd, yd, wd, ball_mode)`: the desired velocity in the robot's own frame and the ball device's mode
for this frame (see `envs.world`). They are evaluated every control frame, so they react to what
the ball and the other robots do (closed loop). All embed "ball gazing": the robot turns to face the
ball (or its kick target) while it moves, as the paper's macro actions do.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from envs.kernels import gaze_commands
from envs.world import BALL_FREE, BALL_HOLD, BALL_KICK, World

_pack_into = struct.pack_into

Command = tuple[float, float, float, int]

POS_GAIN = 2.5  # 1/s: position error -> speed
TURN_GAIN = 5.0  # 1/s: heading error -> turn rate
BLOCK_FRACTION = 0.35  # where `block_pass_way` stands on the pass line, from the ball
DRIBBLE_SPEED_RATIO = 0.9  # a dribbler's speed over its top speed


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def xy(world: World, i: int) -> tuple[float, float]:
    """Position of body i (the ball is body `world.n_robots`) as plain floats."""
    st = world.s[i]
    return st[1], st[2]


def ball(world: World) -> tuple[float, float, float, float]:
    """Ball (x, y, vx, vy) as plain floats."""
    _, x, y, vx, vy, _ = world.s[world.n_robots]
    return x, y, vx, vy


def go_to(world: World, i: int, tx: float, ty: float, face: float, speed: float | None = None,
          ball_mode: int = BALL_FREE) -> Command:
    """Drive robot i towards (tx, ty) at up to `speed` (by default its top speed) while turning to
    absolute heading `face`."""
    th, x, y = world.s[i][:3]
    vmax = world.max_speeds[i] if speed is None else speed
    ex, ey = tx - x, ty - y
    dist = math.hypot(ex, ey)
    v = min(vmax, POS_GAIN * dist)
    if dist > 1e-6:
        ex, ey = ex / dist * v, ey / dist * v
    c, s = math.cos(th), math.sin(th)
    return (c * ex + s * ey, -s * ex + c * ey, TURN_GAIN * _wrap(face - th), ball_mode)


def face_point(world: World, i: int, px: float, py: float) -> float:
    x, y = xy(world, i)
    return math.atan2(py - y, px - x)


def hold(world: World, i: int, tx: float, ty: float) -> Command:
    """Stay at (tx, ty) gazing at the ball."""
    bx, by = xy(world, world.n_robots)
    return go_to(world, i, tx, ty, face_point(world, i, bx, by))


def approach_and_kick(world: World, i: int, tx: float, ty: float, ball_mode: int = BALL_KICK) -> Command:
    """Get behind the ball on the line from (tx, ty) through the ball, then drive through it.

    The kicker is armed only once the robot is lined up, so a robot circling the ball does not kick
    it the wrong way. With `ball_mode=BALL_HOLD` the same approach traps the ball instead (dribbling).
    """
    p = world.params
    x, y = xy(world, i)
    bx, by = xy(world, world.n_robots)
    aim = math.atan2(ty - by, tx - bx)
    ux, uy = math.cos(aim), math.sin(aim)
    # Robot position in the frame of the kick line: along < 0 means behind the ball.
    rx, ry = x - bx, y - by
    along, lateral = rx * ux + ry * uy, -rx * uy + ry * ux
    reach = p.robot_radius + p.ball_radius
    lined_up = along < -reach * 0.8 and abs(lateral) < 0.08 and abs(_wrap(aim - world.s[i][0])) < 0.15
    if lined_up:
        # Push through the ball along the kick line, correcting the lateral error.
        gx, gy = bx + ux * 0.3, by + uy * 0.3
        return go_to(world, i, gx, gy, aim, ball_mode=ball_mode)
    stage = reach + 0.25
    if along > -reach or abs(lateral) > 0.3:
        # Not behind the ball yet: go round it on a circle of radius `stage`, on the near side.
        phi = math.atan2(ry, rx)
        side = 1.0 if _wrap(phi - (aim + math.pi)) < 0 else -1.0
        step = min(0.9, abs(_wrap(phi - (aim + math.pi))))
        phi2 = phi + side * step
        gx, gy = bx + stage * math.cos(phi2), by + stage * math.sin(phi2)
        return go_to(world, i, gx, gy, math.atan2(by - y, bx - x))
    gx, gy = bx - ux * (reach + 0.05), by - uy * (reach + 0.05)
    return go_to(world, i, gx, gy, aim, speed=0.8)


def turn_around_ball(world: World, i: int, direction: int, radius: float = 0.55, step: float = 0.6) -> Command:
    """Orbit the ball at `radius`, counter-clockwise (direction=+1, turning left) or clockwise (-1)."""
    x, y = xy(world, i)
    bx, by = xy(world, world.n_robots)
    phi = math.atan2(y - by, x - bx) + direction * step
    gx, gy = bx + radius * math.cos(phi), by + radius * math.sin(phi)
    return go_to(world, i, gx, gy, math.atan2(by - y, bx - x))


def block_pass_way(world: World, i: int, rx: float, ry: float, fraction: float = BLOCK_FRACTION) -> Command:
    """Stand on the pass line from the ball to a receiver at (rx, ry), `fraction` of the way along."""
    bx, by = xy(world, world.n_robots)
    gx, gy = bx + fraction * (rx - bx), by + fraction * (ry - by)
    return go_to(world, i, gx, gy, face_point(world, i, bx, by))


def intercept(world: World, i: int, horizon: float = 3.0) -> Command:
    """Move to the earliest point of the ball's rolling path the robot can reach in time."""
    gx, gy = intercept_point(world, i, horizon)
    bx, by = xy(world, world.n_robots)
    return go_to(world, i, gx, gy, face_point(world, i, bx, by))


def mark(world: World, i: int, ox: float, oy: float, gx: float, gy: float, gap: float = 0.8) -> Command:
    """Block an opponent at (ox, oy): stand `gap` m from it towards the goal at (gx, gy)."""
    dx, dy = gx - ox, gy - oy
    d = math.hypot(dx, dy) or 1.0
    bx, by = xy(world, world.n_robots)
    tx, ty = ox + dx / d * gap, oy + dy / d * gap
    return go_to(world, i, tx, ty, face_point(world, i, bx, by))


def receive(world: World, i: int, home_x: float, home_y: float) -> Command:
    """Face the ball; if it is rolling towards the robot, step into its path and trap it."""
    x, y = xy(world, i)
    bx, by, vx, vy = ball(world)
    speed = math.hypot(vx, vy)
    face = face_point(world, i, bx, by)
    if speed > 0.3:
        ux, uy = vx / speed, vy / speed
        along = (x - bx) * ux + (y - by) * uy
        if along > 0.0:  # coming our way: go to the closest point of its path
            px, py = bx + ux * along, by + uy * along
            return go_to(world, i, px, py, face, ball_mode=BALL_HOLD)
    return go_to(world, i, home_x, home_y, face, ball_mode=BALL_HOLD)


def dribble_to(world: World, i: int, tx: float, ty: float, speed_ratio: float = DRIBBLE_SPEED_RATIO) -> Command:
    """Carry the ball with the ball-handling device towards (tx, ty) at `speed_ratio` of the robot's top
    speed; fetch it first if needed."""
    if i in world.in_region or world.last_touch == i and _holding(world, i):
        return go_to(world, i, tx, ty, face_point(world, i, tx, ty), speed=speed_ratio * world.max_speeds[i],
                     ball_mode=BALL_HOLD)
    return approach_and_kick(world, i, tx, ty, ball_mode=BALL_HOLD)


def _holding(world: World, i: int) -> bool:
    x, y = xy(world, i)
    bx, by = xy(world, world.n_robots)
    p = world.params
    return math.hypot(bx - x, by - y) < p.robot_radius + p.ball_radius + 0.05


# ------------------------------------------------------------------ 5-on-4 game (paper §4.1) additions
def has_ball(world: World, i: int) -> bool:
    """True while the ball sits at robot i's ball device: touching its front, within ~37° of its heading."""
    th, x, y = world.s[i][:3]
    bx, by = xy(world, world.n_robots)
    dx, dy = bx - x, by - y
    p = world.params
    reach = p.robot_radius + p.ball_radius + 0.05
    d2 = dx * dx + dy * dy
    return d2 < reach * reach and math.cos(th) * dx + math.sin(th) * dy > 0.8 * math.sqrt(d2)


def turn_and_kick(world: World, i: int, tx: float, ty: float, tol: float = 0.08) -> Command:
    """Kick the ball toward (tx, ty): with the ball held, turn on the spot carrying it (`BALL_HOLD`) and
    fire once facing the target within `tol` rad; without it, approach and kick (`approach_and_kick`)."""
    if not has_ball(world, i):
        return approach_and_kick(world, i, tx, ty)
    th, x, y = world.s[i][:3]
    aim = math.atan2(ty - y, tx - x)
    mode = BALL_KICK if abs(_wrap(aim - th)) < tol else BALL_HOLD
    return go_to(world, i, x, y, aim, ball_mode=mode)


def intercept_point(world: World, i: int, horizon: float = 3.0, tol: float = 0.02) -> tuple[float, float]:
    """Where `intercept` heads: the earliest point of the ball's rolling path robot i reaches in time
    (the ball itself when it is slow, the path's point at `horizon` s when none is reachable).

    Searched by safe steps rather than a fixed grid: while the robot is still a gap g short of the
    path point at time t, no point before t + g / (robot speed + ball speed) can be reached, so a
    handful of steps find the earliest point to within `tol` s."""
    p = world.params
    x, y = xy(world, i)
    bx, by, vx, vy = ball(world)
    speed = math.hypot(vx, vy)
    if speed <= 0.3:
        return bx, by
    ux, uy = vx / speed, vy / speed
    decel, vmax, r = p.ball_rolling_decel, world.max_speeds[i], p.robot_radius
    t_stop = speed / decel
    t = 0.0
    while True:
        tr = min(t, t_stop)
        s = speed * tr - 0.5 * decel * tr * tr
        px, py = bx + ux * s, by + uy * s
        gap = math.hypot(px - x, py - y) - r - vmax * t
        if gap <= 0.0 or t >= horizon:
            return px, py
        t = min(horizon, t + max(tol, gap / (vmax + max(0.0, speed - decel * tr))))


def pass_and_go(world: World, i: int, gx: float, gy: float, stop: float = 2.0) -> Command:
    """Pass-and-go: run toward the goal at (gx, gy) at full speed, gazing at the ball, stopping `stop` m
    short of it. The ball device stays off (`BALL_FREE`) so the robot does not re-trap its own kick."""
    x, y = xy(world, i)
    d = math.hypot(gx - x, gy - y)
    if d > stop:
        k = (d - stop) / d
        tx, ty = x + (gx - x) * k, y + (gy - y) * k
    else:
        tx, ty = x, y
    bx, by = xy(world, world.n_robots)
    return go_to(world, i, tx, ty, face_point(world, i, bx, by))


def go_to_gazing(world: World, jobs: list[float], out: np.ndarray) -> None:
    """`go_to` for many robots at once, each gazing at the ball: `jobs` is flat, i, tx, ty, i, tx, ty,
    ...; for each, `out[i]` = (xd, yd, wd) driving robot i to (tx, ty) at up to its top speed. `out`
    is an (n_robots, 3) float array such as `world.commands`. Compiled (`envs.kernels`): as a Python
    loop it was the largest part of a 5-on-4 frame's scripts; flat jobs
    pack without a per-robot tuple."""
    rows = np.empty((len(jobs) // 3, 3))
    _pack_into(f"{len(jobs)}d", rows, 0, *jobs)
    _, bx, by = world.s[world.n_robots][:3]  # the ball's row of `_flat` misses a hold's move
    gaze_commands(world._flat, rows, out, bx, by, world._speed_array, POS_GAIN, TURN_GAIN)
