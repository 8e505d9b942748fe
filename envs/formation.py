"""Geometry of the 5-on-4 game's scripted players (paper §4.1): plain-float helpers, no physics.

- `rectangle_slots`: the receivers' formation, a rectangle around the ball whose sides are the
  spacing receivers keep to their nearest teammates;
- `assign_slots`: which receiver takes which corner (least total squared travel);
- `mark_pairs`: which defender blocks which receiver (nearest pairs first, one defender per receiver);
- `open_goal_point`, `open_goal_gap`: where in the goal mouth to shoot (farthest from every robot's
  body), and how clear that shot is;
- `teammate_order`: the documented order of the receivers as one player sees them.

Positions are (x, y) tuples in the field frame of `envs.field`. `assign_slots` and `mark_pairs` run
every replan and were a third of a 5-on-4 replan's instructions as Python; their loops are compiled
(`envs.kernels`).
"""

from __future__ import annotations

import itertools
import math
import struct

import numpy as np

from envs.field import FieldSpec
from envs.kernels import _detour, around_area as _around_area, best_assignment, nearest_pairs

# Injective maps of k receivers onto the 4 corners, for k = 0..4, as tuples and as the kernel's rows.
_PERMS = [list(itertools.permutations(range(4), k)) for k in range(5)]
_PERM_ROWS = [np.array(perms, dtype=np.int64).reshape(len(perms), k) for k, perms in enumerate(_PERMS)]
_flatten, _pack_into = itertools.chain.from_iterable, struct.pack_into
# All of them in one table for `kernels_offense.offense_plan`: PERM_TABLE[k, :PERM_COUNTS[k], :k].
PERM_COUNTS = np.array([len(perms) for perms in _PERMS], dtype=np.int64)
PERM_TABLE = np.zeros((5, 24, 4), dtype=np.int64)
for _k, _rows in enumerate(_PERM_ROWS):
    PERM_TABLE[_k, : len(_rows), :_k] = _rows


def rectangle_slots(field: FieldSpec, cx: float, cy: float, length: float, width: float,
                    inset: float) -> list[tuple[float, float]]:
    """Corners of a `length` (along x) × `width` (along y) rectangle centred at (cx, cy), shifted as a
    whole (never deformed) to lie `inset` m inside the lines. Order: (+x,+y), (+x,-y), (-x,+y), (-x,-y)."""
    hl, hw = length / 2.0, width / 2.0
    mx = max(0.0, field.half_length - inset - hl)
    my = max(0.0, field.half_width - inset - hw)
    cx, cy = min(max(cx, -mx), mx), min(max(cy, -my), my)
    return [(cx + hl, cy + hw), (cx + hl, cy - hw), (cx - hl, cy + hw), (cx - hl, cy - hw)]


def assign_slots(positions: list[tuple[float, float]], slots: list[tuple[float, float]]) -> list[int]:
    """Corner index for each of (at most 4) positions: the injective assignment of least total squared
    distance; ties go to the first in `itertools.permutations` order, so it is deterministic."""
    k = len(positions)
    xy = np.empty(2 * (k + 4))
    _pack_into(f"{2 * (k + 4)}d", xy, 0, *_flatten(positions), *_flatten(slots))
    return list(_PERMS[k][best_assignment(xy, k, PERM_TABLE, PERM_COUNTS, 2.0)])


def mark_pairs(defenders: list[tuple[float, float]], receivers: list[tuple[float, float]]) -> list[int]:
    """Receiver index each defender blocks: nearest defender–receiver pairs first, each receiver blocked
    by at most one defender (a defender left over, when there are more defenders, takes its nearest)."""
    nd, nr = len(defenders), len(receivers)
    xy = np.empty(2 * (nd + nr))
    _pack_into(f"{2 * (nd + nr)}d", xy, 0, *_flatten(defenders), *_flatten(receivers))
    out = np.empty(nd, np.int64)
    nearest_pairs(xy, nd, nr, 2.0, out)
    return out.tolist()


def _segment_distance(px: float, py: float, qx: float, qy: float, x: float, y: float) -> float:
    dx, dy = qx - px, qy - py
    t = ((x - px) * dx + (y - py) * dy) / (dx * dx + dy * dy or 1.0)
    t = min(max(t, 0.0), 1.0)
    return math.hypot(px + t * dx - x, py + t * dy - y)


def _open_goal(field: FieldSpec, px: float, py: float, blockers: list[tuple[float, float]], side: int,
               margin: float, n: int) -> tuple[tuple[float, float], float]:
    gx = side * field.half_length
    half = field.goal_width / 2.0 - margin
    best, best_gap = (gx, 0.0), -1.0
    for k in range(n):
        gy = -half + 2.0 * half * k / (n - 1) if n > 1 else 0.0
        gap = min((_segment_distance(px, py, gx, gy, bx, by) for bx, by in blockers), default=math.inf)
        if gap > best_gap + 1e-9:
            best, best_gap = (gx, gy), gap
    return best, best_gap


def open_goal_point(field: FieldSpec, px: float, py: float, blockers: list[tuple[float, float]],
                    side: int = 1, margin: float = 0.25, n: int = 5) -> tuple[float, float]:
    """Aim point on the goal line of goal `side` for a shot from (px, py): of `n` points spread over the
    mouth (`margin` m inside each post), the one whose shot line passes farthest from every blocker."""
    return _open_goal(field, px, py, blockers, side, margin, n)[0]


def open_goal_gap(field: FieldSpec, px: float, py: float, blockers: list[tuple[float, float]],
                  side: int = 1, margin: float = 0.25, n: int = 5) -> float:
    """How clear the shot at `open_goal_point` is: the distance (m) from its shot line to the nearest
    blocker's centre (`kernels_offense.open_goal_gap` compiles it for the 5-on-4 dribbler)."""
    return _open_goal(field, px, py, blockers, side, margin, n)[1]


def teammate_order(s: list, me: int, mates: list[int], mode: str) -> list[int]:
    """The receivers of player `me` in order (body states `s` as in `World.s`).

    "bearing": by the bearing from `me`'s heading, clockwise-most first: bearings in (-pi, pi] sorted
               ascending, so receiver 1 is the one most to the right (from behind-right through the
               front to behind-left), receiver 4 the one most to the left.
    "distance": nearest first.
    Ties go to the lower body index.
    """
    th, x, y = s[me][0], s[me][1], s[me][2]
    if mode == "distance":
        key = [(s[j][1] - x) ** 2 + (s[j][2] - y) ** 2 for j in mates]
    else:
        key = [math.remainder(math.atan2(s[j][2] - y, s[j][1] - x) - th, 2.0 * math.pi) for j in mates]
    return [j for _, j in sorted(zip(key, mates))]


def block_point(ox: float, oy: float, gx: float, gy: float, gap: float) -> tuple[float, float]:
    """Where a defender "blocks" an opponent at (ox, oy): `gap` m from it on the line to the goal (gx, gy)."""
    dx, dy = gx - ox, gy - oy
    d = math.hypot(dx, dy) or 1.0
    return ox + dx / d * gap, oy + dy / d * gap


def detour(x: float, y: float, tx: float, ty: float, cx: float, cy: float, clearance: float) -> tuple[float, float]:
    """Next waypoint from (x, y) to (tx, ty) that keeps `clearance` m from an obstacle at (cx, cy):
    the target itself when the straight path is clear, else the point `clearance` m from the obstacle
    on the robot's side of the path (straight away from it when the robot is already too close)."""
    return _detour(x, y, tx, ty, cx, cy, clearance)  # compiled (`kernels._detour`)


def around_area(x: float, y: float, tx: float, ty: float, x_in: float, y_in: float,
                margin: float = 0.1) -> tuple[float, float]:
    """Next waypoint from (x, y) to (tx, ty), both outside the area {X >= x_in, |Y| <= y_in} (a padded
    penalty area in front of the +x goal), so that the way does not cut through it: the target when the
    straight way is clear, else the area's front corner (grown by `margin`) on the robot's side when it
    stands beside the area, or on the target's side when it stands in front of it."""
    return _around_area(x, y, tx, ty, x_in, y_in, margin)  # compiled (`kernels.around_area`)
