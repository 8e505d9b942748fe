"""Egocentric features of the 5-on-4 behaviour modules and the other's view reconstruction (paper §4).

Everything here reads an attacker's *own* observation: omni-camera (bearing, distance) pairs in its
own frame (bearing rad ccw from its heading, distance clipped to the camera's ``max_range``), laid
out as the names of ``layout`` say (the env's ``observation_names``; this module does not import
the env). Nothing reads the simulator's truth.

Features (each a small tuple of floats; ``*_state`` bins them into a module's state index)
    pass to receiver i  ``pass_features(obs, i)``: (distance to receiver i, clearance of the pass line:
                        the least distance of any defender from the segment me -> receiver i,
                        marker: the least distance of any defender from receiver i, pressure: the
                        nearest defender's distance from me)
    dribble-shoot       ``shot_features(obs)``: (distance to the attacked goal's centre, clearance of the
                        shot line: the least distance of any defender from the segment me -> the open
                        part of the mouth (the post-to-post point farthest from every defender line),
                        ahead: the number of defenders in front within 2 m of my way to the goal centre)
    receive             ``receive_features(obs)`` of a *receiver's* observation: (distance to the ball,
                        clearance of the incoming ball line ball -> me, my marker's distance, my
                        distance to the attacked goal, defenders ahead of me on my way to it)

Other's view reconstruction (``reconstruct_view(obs, i)``), paper §4 step 2: from the passer's own
observation, every observed object (ball, teammates, defenders, goal centre and posts, own goal) is
placed in the passer's frame, ``p = d (cos b, sin b)``; receiver i's pose is estimated as its observed
position with its heading pointing at the ball (the scripted receivers "face the ball"; the passer
cannot see headings); every object is re-expressed in that frame and clipped to ``max_range`` (the
receiver's omni camera sees all round, up to its range); the receiver's teammates are the passer and
the other three receivers, in the receiver's own bearing order; its defenders nearest first. The
result is a full observation vector in the same layout (``is_passer`` 0; the normal camera, odometry,
ball device and kicker entries, which the passer cannot know, are NaN; ``time_left`` copied), so the
receive module evaluates the reconstructed view exactly as it evaluates a real one. Objects beyond the
passer's own range (observed at the clip distance) are placed at that distance along their bearing:
the best the passer knows. ``Scene(obs).seen_from(i)`` is the same estimate without the rotation
(positions relative to receiver i, clipped to the range): the gate uses it, as it skips the rotation,
which the rotation-free features do not need. In noise-free situations within range and with the
receiver facing the ball the reconstruction equals the simulator's observation of that receiver
(``tests/test_gate.py``); the features above are heading-free (distances and clearances), so they are
right whatever its heading.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

N_RECEIVERS = 4
N_DEFENDERS = 4
MAX_RANGE = 12.0  # the omni camera's range (envs.sensors.OmniCamera.max_range)


def _wrap(a: float) -> float:
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


class ObsLayout:
    """Indices of the entries the features use, looked up by name in an attacker's observation names."""

    def __init__(self, names: Sequence[str]):
        names = list(names)
        self.names = tuple(names)
        self.size = len(names)

        def at(name: str) -> int:
            try:
                return names.index(name)
            except ValueError:
                raise KeyError(f"observation has no entry {name!r}") from None

        pair = lambda p: (at(p + "_bearing"), at(p + "_distance"))  # noqa: E731
        self.ball = pair("ball")
        self.receivers = [pair(f"receiver{k}") for k in range(1, N_RECEIVERS + 1)]
        self.defenders = [pair(f"defender{k}") for k in range(1, N_DEFENDERS + 1)]
        self.goal = pair("goal")
        self.left_post = pair("goal_left_post")
        self.right_post = pair("goal_right_post")
        self.own_goal = pair("own_goal")
        self.is_passer = at("is_passer")
        self.time_left = names.index("time_left") if "time_left" in names else None


def _xy(obs, pair) -> tuple[float, float]:
    b, d = float(obs[pair[0]]), float(obs[pair[1]])
    return d * math.cos(b), d * math.sin(b)


def seg_dist(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance of point p from the segment a-b."""
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 <= 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


def _line_clearance(points, ax, ay, bx, by, cap: float = MAX_RANGE) -> float:
    """``min(seg_dist(p, a, b) for p in points)``, at most ``cap``; inlined: it runs ~80 times a decision."""
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    hypot, best = math.hypot, cap
    for px, py in points:
        t = 0.0 if L2 <= 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
        d = hypot(px - ax - t * dx, py - ay - t * dy)
        if d < best:
            best = d
    return best


class Scene:
    """The observed positions of one attacker's observation, in its own frame (x ahead, y left), computed once."""

    __slots__ = ("ball", "receivers", "defenders", "goal", "left_post", "right_post")

    def __init__(self, obs, layout: ObsLayout):
        o = obs.tolist() if hasattr(obs, "tolist") else list(obs)

        def xy(pair):
            d = o[pair[1]]
            return d * math.cos(o[pair[0]]), d * math.sin(o[pair[0]])

        self.ball = xy(layout.ball)
        self.receivers = [xy(p) for p in layout.receivers]
        self.defenders = [xy(p) for p in layout.defenders]
        self.goal, self.left_post, self.right_post = xy(layout.goal), xy(layout.left_post), xy(layout.right_post)

    def seen_from(self, i: int, max_range: float = MAX_RANGE) -> "Scene":
        """The scene as receiver ``i`` would see it: positions relative to it, clipped to ``max_range``.

        Rotation-free (its heading is unknown), which is all the distance-based features need; equal
        to ``Scene(reconstruct_view(obs, i))`` up to that rotation."""
        rx, ry = self.receivers[i]

        def rel(p):
            dx, dy = p[0] - rx, p[1] - ry
            d = math.hypot(dx, dy)
            return (dx * max_range / d, dy * max_range / d) if d > max_range else (dx, dy)

        out = Scene.__new__(Scene)
        out.ball = rel(self.ball)
        out.receivers = [rel((0.0, 0.0))] + [rel(p) for k, p in enumerate(self.receivers) if k != i]
        out.defenders = [rel(p) for p in self.defenders]
        out.goal, out.left_post, out.right_post = rel(self.goal), rel(self.left_post), rel(self.right_post)
        return out


def _scene(obs, layout) -> Scene:
    return obs if isinstance(obs, Scene) else Scene(obs, layout)


def pass_features(obs, i: int, layout: ObsLayout) -> tuple[float, float, float, float]:
    """(distance, pass-line clearance, marker distance, pressure) of receiver ``i`` (0-based) in ``obs``'s frame.

    pressure: the nearest defender's distance from me (a pressed passer loses the ball while turning).
    ``obs`` may be a ``Scene`` of it."""
    sc = _scene(obs, layout)
    rx, ry = sc.receivers[i]
    dfn = sc.defenders
    marker = min([math.hypot(x - rx, y - ry) for x, y in dfn] + [MAX_RANGE])
    pressure = min([math.hypot(x, y) for x, y in dfn] + [MAX_RANGE])
    return math.hypot(rx, ry), _line_clearance(dfn, 0.0, 0.0, rx, ry), marker, pressure


def defenders_ahead(dfn, gx: float, gy: float, width: float = 2.0) -> int:
    """Defenders in front of me (toward (gx, gy)) within ``width`` m of the segment me -> (gx, gy)."""
    return sum(1 for x, y in dfn if x * gx + y * gy > 0.0 and seg_dist(x, y, 0.0, 0.0, gx, gy) < width)


def open_goal_point(obs, layout: ObsLayout, n: int = 5) -> tuple[float, float]:
    """Of ``n`` points spread between the posts, the one whose line from me passes farthest from every defender."""
    sc = _scene(obs, layout)
    (lx, ly), (rx, ry), dfn = sc.left_post, sc.right_post, sc.defenders
    best, best_c = (0.5 * (lx + rx), 0.5 * (ly + ry)), -1.0
    for k in range(n):
        t = (k + 0.5) / n
        gx, gy = lx + t * (rx - lx), ly + t * (ry - ly)
        c = _line_clearance(dfn, 0.0, 0.0, gx, gy)
        if c > best_c:
            best, best_c = (gx, gy), c
    return best


def shot_features(obs, layout: ObsLayout) -> tuple[float, float, float]:
    """(goal distance, shot-line clearance to the open part of the mouth, defenders ahead on the way to the goal)."""
    sc = _scene(obs, layout)
    ox, oy = open_goal_point(sc, layout)
    gx, gy = sc.goal
    dfn = sc.defenders
    return math.hypot(gx, gy), _line_clearance(dfn, 0.0, 0.0, ox, oy), float(defenders_ahead(dfn, gx, gy))


def receive_features(obs, layout: ObsLayout) -> tuple[float, float, float, float, float]:
    """(ball distance, incoming-line clearance, marker distance, goal distance, defenders ahead) from a
    receiver's own view (``obs`` its observation, or a ``Scene``, e.g. ``Scene(...).seen_from(i)``)."""
    sc = _scene(obs, layout)
    bx, by = sc.ball
    gx, gy = sc.goal
    dfn = sc.defenders
    marker = min([math.hypot(x, y) for x, y in dfn] + [MAX_RANGE])
    return (math.hypot(bx, by), _line_clearance(dfn, bx, by, 0.0, 0.0), marker, math.hypot(gx, gy),
            float(defenders_ahead(dfn, gx, gy)))


def reconstruct_view(obs, i: int, layout: ObsLayout, max_range: float = MAX_RANGE) -> np.ndarray:
    """Receiver ``i``'s (0-based, in ``obs``'s receiver order) observation, estimated from ``obs`` alone."""
    rx, ry = _xy(obs, layout.receivers[i])
    bx, by = _xy(obs, layout.ball)
    heading = math.atan2(by - ry, bx - rx)  # it faces the ball
    c, s = math.cos(heading), math.sin(heading)

    def view(x: float, y: float) -> tuple[float, float]:
        dx, dy = x - rx, y - ry
        return _wrap(math.atan2(-s * dx + c * dy, c * dx + s * dy)), min(math.hypot(dx, dy), max_range)

    out = np.full(layout.size, np.nan, dtype=np.float64)
    out[layout.is_passer] = 0.0
    if layout.time_left is not None:
        out[layout.time_left] = obs[layout.time_left]
    out[list(layout.ball)] = view(bx, by)
    mates = [(0.0, 0.0)] + [_xy(obs, layout.receivers[k]) for k in range(N_RECEIVERS) if k != i]
    mates_view = sorted((view(x, y) for x, y in mates), key=lambda bd: bd[0])  # clockwise-most first
    for pair, bd in zip(layout.receivers, mates_view):
        out[list(pair)] = bd
    dfn_view = sorted((view(*_xy(obs, p)) for p in layout.defenders), key=lambda bd: bd[1])  # nearest first
    for pair, bd in zip(layout.defenders, dfn_view):
        out[list(pair)] = bd
    for pair in (layout.goal, layout.left_post, layout.right_post, layout.own_goal):
        out[list(pair)] = view(*_xy(obs, pair))
    return out


def bin_index(value: float, edges: Sequence[float]) -> int:
    """Number of ``edges`` (ascending) that ``value`` is >= to: 0 .. len(edges)."""
    k = 0
    for e in edges:
        if value >= e:
            k += 1
        else:
            break
    return k


class FeatureBins:
    """Bins a feature tuple into one state index (mixed radix, first feature most significant)."""

    def __init__(self, edges: Sequence[Sequence[float]]):
        self.edges = [tuple(float(e) for e in es) for es in edges]
        for es in self.edges:
            if list(es) != sorted(es):
                raise ValueError(f"bin edges must be ascending, got {es}")
        self.sizes = [len(es) + 1 for es in self.edges]
        self.n_states = int(np.prod(self.sizes))

    def __call__(self, features: Sequence[float]) -> int:
        if len(features) != len(self.edges):
            raise ValueError(f"expected {len(self.edges)} features, got {len(features)}")
        s = 0
        for f, es, n in zip(features, self.edges, self.sizes):
            s = s * n + bin_index(f, es)
        return s
