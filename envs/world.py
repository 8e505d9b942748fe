"""pymunk physics of an MSL field: omni-directional robots with a pinball-like kicker, a ball, goals.

One `World` owns one `pymunk.Space`, rebuilt on every `reset` so an episode never inherits contact
caches from the previous one (that keeps seeded episodes bit-for-bit reproducible).

Robots are dynamic discs commanded by (xd, yd, wd) in their own frame. Commands are clipped to the
speed limits and reached under acceleration limits; collisions between robots, ball, goal frames and
the carpet walls are resolved by pymunk. The ball rolls with a constant rolling deceleration.

Each robot's ball device has three modes per frame (`BALL_*`):
  - `BALL_FREE`: the ball bounces off the robot;
  - `BALL_KICK`: the kicker is armed and fires whenever the ball is inside the kick region in front
    of the robot (the paper's automatic pinball-like kicker), then recharges for `kick_cooldown` s;
  - `BALL_HOLD`: the ball-handling device traps the ball in the kick region and carries it (used to
    receive and to dribble).

The hot loop reads and writes all bodies at once through `pymunk.batch` instead of per-body
properties: one batch call costs about what one body's Vec2d access does, for the whole scene. The
per-robot command limits between the two run compiled (`envs.kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import chain
import math
import struct

import numpy as np
import pymunk
import pymunk.batch as pb

from envs.field import FieldSpec
from envs.kernels import LIMIT_SPEEDS, body_velocities, limits_size

BALL_FREE, BALL_KICK, BALL_HOLD = 0, 1, 2

_ROBOT, _BALL, _KICK, _WALL = 1, 2, 3, 4
_ffi, _lib = pymunk._chipmunk.ffi, pymunk._chipmunk.lib
_cp_space_step = _lib.cpSpaceStep
_each_body, _set_position, _set_velocity = _lib.cpSpaceEachBody, _lib.cpBodySetPosition, _lib.cpBodySetVelocity
# The setters pymunk's properties call, called directly in `reset`: every property set goes through
# pymunk's Python __setattr__ hook first, and a reset makes about a hundred of them.
_set_angle, _set_sensor = _lib.cpBodySetAngle, _lib.cpShapeSetSensor
_set_type, _set_elasticity, _set_friction = (_lib.cpShapeSetCollisionType, _lib.cpShapeSetElasticity,
                                             _lib.cpShapeSetFriction)
# pymunk.batch's own iterators, called directly: its get/set_space_bodies rebuild the same
# pmBatchedData and look these up on every call, which cost more than the C loop itself.
_GET_BODIES = _ffi.addressof(_lib, "pmSpaceBodyGetIteratorFuncBatched")
_SET_BODIES = _ffi.addressof(_lib, "pmSpaceBodySetIteratorFuncBatched")
_flatten = chain.from_iterable
_STATE_FIELDS = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_VEL_FIELDS = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY


@dataclass(frozen=True)
class PhysicsParams:
    """Physical constants of robots, ball and simulation (SI units)."""

    frame_dt: float = 1.0 / 30.0  # one control frame = one camera frame (33 ms)
    substeps: int = 2  # pymunk steps per frame; 2 keeps a 6 m/s ball from tunnelling a robot
    robot_radius: float = 0.25
    robot_mass: float = 20.0
    max_speed: float = 1.5  # m/s, translation (every robot's, unless `World(max_speeds=...)` gives each its own)
    max_turn: float = 4.0  # rad/s
    max_accel: float = 3.0  # m/s^2
    max_turn_accel: float = 12.0  # rad/s^2
    ball_radius: float = 0.11
    ball_mass: float = 0.45
    ball_rolling_decel: float = 0.45  # m/s^2, carpet rolling resistance
    ball_elasticity: float = 0.55
    kick_speed: float = 5.0  # m/s, ball speed right after a kick
    kick_cooldown: float = 0.5  # s, kicker recharge time
    kick_depth: float = 0.12  # kick region in front of the robot: depth ...
    kick_half_width: float = 0.12  # ... and half width


class _Body(pymunk.Body):
    """pymunk.Body without the no-op attribute hook of pymunk's typing mixin (paid for every attribute
    pymunk sets while building a body, and a reset builds dozens of them)."""

    __slots__ = ()
    __setattr__ = object.__setattr__


class _Circle(pymunk.Circle):
    __slots__ = ()
    __setattr__ = object.__setattr__


class _Poly(pymunk.Poly):
    __slots__ = ()
    __setattr__ = object.__setattr__


class _Segment(pymunk.Segment):
    __slots__ = ()
    __setattr__ = object.__setattr__


def _shape_props(shape, collision_type: int, elasticity: float, friction: float) -> None:
    """shape.collision_type, .elasticity, .friction = ..., set on the cpShape."""
    _set_type(shape, collision_type)
    _set_elasticity(shape, elasticity)
    _set_friction(shape, friction)


def _batch_data(fields: pb.BodyFields, buf: pb.Buffer):
    """The pmBatchedData that pymunk.batch would build for `fields` and `buf` on every call."""
    data = _ffi.new("pmBatchedData *")
    data.fields = fields.value
    data.floatArray, data.intArray = buf._float_arr, buf._int_arr
    return data


class World:
    """Physics of `n_robots` robots and one ball on an MSL field. `max_speeds` (m/s, one per robot)
    gives robots of different roles their own top translation speed; by default every robot has
    `params.max_speed`."""

    def __init__(self, n_robots: int, field: FieldSpec | None = None, params: PhysicsParams | None = None,
                 max_speeds=None):
        self.field = field or FieldSpec()
        self.params = params or PhysicsParams()
        self.n_robots = n_robots
        speeds = (self.params.max_speed,) * n_robots if max_speeds is None else tuple(map(float, max_speeds))
        if len(speeds) != n_robots or not all(v > 0.0 for v in speeds):
            raise ValueError(f"max_speeds must be {n_robots} speeds > 0, got {max_speeds!r}")
        self.max_speeds = speeds  # plain floats: the behaviours read them every frame
        self._speed_array = np.array(speeds)
        p, dt = self.params, self.params.frame_dt
        # What `kernels.body_velocities` reads (see there).
        self._limits = np.zeros(limits_size(n_robots))
        self._limits[:LIMIT_SPEEDS] = (p.max_accel * dt, (p.max_accel * dt) ** 2, p.max_turn, p.max_turn_accel * dt,
                                       p.ball_rolling_decel * dt)
        self._limits[LIMIT_SPEEDS:] = [x for v in speeds for x in (v, v ** 2)]
        n = n_robots + 1  # bodies: robots 0..n-1, then the ball
        # State mirrors of the pymunk bodies, refreshed after every frame.
        # `s`: per body [angle, x, y, vx, vy, w] as plain floats (pymunk.batch's layout), refreshed
        # every frame; the numpy views `pos`, `angle`, `vel`, `spin` are built from it on demand.
        self.s: list[list[float]] = [[0.0] * 6 for _ in range(n)]
        self._array: np.ndarray | None = None
        self._state_buf = pb.Buffer()
        self._cmd = np.zeros((n, 3))  # (vx, vy, w) written to pymunk each frame; sized in reset
        self._cmd_buf = pb.Buffer()
        # This frame's commands as the kernel reads them. A game that fills this array and passes it
        # to `step` saves the copy a list of commands costs.
        self.commands = np.zeros((n_robots, 3))
        self._pack_cmd = struct.Struct(f"{3 * n_robots}d").pack_into
        self.cooldown = np.zeros(n_robots)
        self.frame = 0
        self.space: pymunk.Space | None = None
        # Per-frame events, cleared at the start of every frame.
        self.touched: set[int] = set()  # robots whose body touched the ball
        self.in_region: set[int] = set()  # robots with the ball inside their kick region
        self.kicked_by = -1  # robot that kicked this frame, or -1
        self.last_touch = -1  # last robot that touched, held or kicked the ball (persists)
        self.on_frame = None  # optional callable, called after every frame (e.g. to record video)

    # ----------------------------------------------------------------------------------- set-up
    def reset(self, robot_poses: np.ndarray, ball_pos, ball_vel=(0.0, 0.0)) -> None:
        """Rebuild the space with robots at `robot_poses` (n × (x, y, heading)) and the ball at `ball_pos`."""
        robot_poses = np.asarray(robot_poses, dtype=float)
        if robot_poses.shape != (self.n_robots, 3):
            raise ValueError(f"robot_poses must have shape ({self.n_robots}, 3), got {robot_poses.shape}")
        p, f = self.params, self.field
        space = pymunk.Space()
        space.iterations = 10
        self._shape_robot: dict[pymunk.Shape, int] = {}
        for i, (x, y, th) in enumerate(robot_poses):
            body = _Body(p.robot_mass, pymunk.moment_for_circle(p.robot_mass, 0, p.robot_radius))
            _set_position(body._body, (float(x), float(y)))
            _set_angle(body._body, float(th))
            disc = _Circle(body, p.robot_radius)
            _shape_props(disc._shape, _ROBOT, 0.3, 0.4)
            r, d, w = p.robot_radius, p.kick_depth, p.kick_half_width
            region = _Poly(body, [(r - 0.02, -w), (r + d, -w), (r + d, w), (r - 0.02, w)])
            _set_sensor(region._shape, True)
            _set_type(region._shape, _KICK)
            space.add(body, disc, region)
            self._shape_robot[disc] = i
            self._shape_robot[region] = i
        ball = _Body(p.ball_mass, pymunk.moment_for_circle(p.ball_mass, 0, p.ball_radius))
        _set_position(ball._body, (float(ball_pos[0]), float(ball_pos[1])))
        _set_velocity(ball._body, (float(ball_vel[0]), float(ball_vel[1])))
        ball_shape = _Circle(ball, p.ball_radius)
        _shape_props(ball_shape._shape, _BALL, p.ball_elasticity, 0.2)
        space.add(ball, ball_shape)
        self._ball = ball
        self._add_walls(space)
        # Each space's callbacks get that space's own shape -> robot map as `data`: an old space
        # freed after a reset still reports separations, and must not look into the new map.
        space.on_collision(_ROBOT, _BALL, begin=self._on_touch, data=self._shape_robot)
        # begin/separate fire only when the overlap starts or ends (pre_solve would call into Python
        # every substep while a robot holds the ball).
        space.on_collision(_KICK, _BALL, begin=self._on_region_enter, separate=self._on_region_leave,
                           data=self._shape_robot)
        self.space = space
        self._cp_space = space._space
        self._check_body_order()
        self.cooldown[:] = 0.0
        self.kicked_recently = False
        self._out = [0.0] * (3 * (self.n_robots + 1))
        self.frame = 0
        self.last_touch = -1
        self.touched, self.in_region, self.kicked_by = set(), set(), -1
        self._overlap: set[int] = set()  # kick regions overlapping the ball right now
        dt = p.frame_dt
        self._substep = dt / p.substeps
        self._hold_reach = p.robot_radius + p.ball_radius + 0.01
        # The first read goes through pymunk.batch, which sizes the buffer; later reads refill the
        # same memory in place (same bodies), so one view of it serves the whole episode.
        buf = self._state_buf
        buf.clear()
        pb.get_space_bodies(self.space, _STATE_FIELDS, buf)
        self._flat = np.frombuffer(buf.float_buf(), dtype=np.float64)
        self._rows = self._flat[: 6 * (self.n_robots + 1)].reshape(-1, 6)
        self._state_arr, self._state_data = buf._float_arr, _batch_data(_STATE_FIELDS, buf)
        self.s = self._rows.tolist()
        self._array = None

    def _add_walls(self, space: pymunk.Space) -> None:
        f = self.field
        hx, hy = f.half_length, f.half_width
        cx, cy = hx + f.margin, hy + f.margin
        segs = [((-cx, -cy), (cx, -cy)), ((cx, -cy), (cx, cy)), ((cx, cy), (-cx, cy)), ((-cx, cy), (-cx, -cy))]
        gw, gd = f.goal_width / 2.0, f.goal_depth
        for s in (-1, 1):  # goal frames: two side nets and the back net
            segs += [((s * hx, gw), (s * (hx + gd), gw)), ((s * hx, -gw), (s * (hx + gd), -gw)),
                     ((s * (hx + gd), -gw), (s * (hx + gd), gw))]
        static = space.static_body
        for a, b in segs:
            seg = _Segment(static, a, b, 0.02)
            _shape_props(seg._shape, _WALL, 0.4, 0.5)
            space.add(seg)

    def _check_body_order(self) -> None:
        # pymunk.batch walks bodies in native order: robots, then the ball, then the static body
        # that holds the walls. The mirrors rely on the first n + 1 being robots and ball.
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        got = list(np.frombuffer(ids.int_buf(), dtype=np.intp))
        want = [b.id for b in self.space.bodies]
        if got[: len(want)] != want or len(want) != self.n_robots + 1:
            raise RuntimeError("pymunk body order differs from insertion order")
        self._cmd = np.zeros((len(got), 3))  # trailing static rows stay zero
        self._cmd_buf = pb.Buffer()
        self._cmd_buf.set_float_buf(self._cmd)
        self._cmd_arr, self._cmd_data = self._cmd_buf._float_arr, _batch_data(_VEL_FIELDS, self._cmd_buf)

    # ------------------------------------------------------------------------- collision events
    def _on_touch(self, arbiter: pymunk.Arbiter, space, shape_robot: dict) -> None:
        a, b = arbiter.shapes
        i = shape_robot[a if a.collision_type == _ROBOT else b]
        self.touched.add(i)
        self.last_touch = i

    @staticmethod
    def _region_robot(arbiter: pymunk.Arbiter, shape_robot: dict) -> int:
        a, b = arbiter.shapes
        return shape_robot[a if a.collision_type == _KICK else b]

    def _on_region_enter(self, arbiter: pymunk.Arbiter, space, shape_robot: dict) -> None:
        i = self._region_robot(arbiter, shape_robot)
        self._overlap.add(i)
        self.in_region.add(i)  # counts for this frame even if the ball leaves again within it

    def _on_region_leave(self, arbiter: pymunk.Arbiter, space, shape_robot: dict) -> None:
        if shape_robot is self._shape_robot:  # not a separation reported by a freed old space
            self._overlap.discard(self._region_robot(arbiter, shape_robot))

    # ------------------------------------------------------------------------------- simulation
    @property
    def state_array(self) -> np.ndarray:
        """(n_robots + 1, 6) read-only array of `s` (angle, x, y, vx, vy, w per body)."""
        if self._array is None:
            self._array = np.array(self.s)
            self._array.flags.writeable = False
        return self._array

    @property
    def angle(self) -> np.ndarray:
        return self.state_array[:, 0]

    @property
    def pos(self) -> np.ndarray:
        return self.state_array[:, 1:3]

    @property
    def vel(self) -> np.ndarray:
        return self.state_array[:, 3:5]

    @property
    def spin(self) -> np.ndarray:
        return self.state_array[:, 5]

    def step(self, commands: np.ndarray, ball_modes: np.ndarray) -> None:
        """Advance one control frame.

        commands: (n_robots, 3) desired (xd, yd, wd) in each robot's own frame; clipped to the limits.
            Any sequence of rows; `self.commands` itself (filled in place) is fastest.
        ball_modes: (n_robots,) `BALL_FREE`, `BALL_KICK` or `BALL_HOLD` per robot for this frame.
        """
        n = self.n_robots
        ball = self.s[n]  # the ball as a hold left it (its row of `_flat` misses that)
        if commands is not self.commands:
            # struct packs the floats straight into the array: half the cost of np.array(commands).
            # The count checks stand in for the bounds checks the kernel does not make.
            if len(commands) != n:
                raise ValueError(f"commands must have {n} rows, got {len(commands)}")
            try:
                self._pack_cmd(self.commands, 0, *_flatten(commands))
            except struct.error as e:
                raise ValueError(f"commands must be {n} rows of (xd, yd, wd): {e}") from None
        body_velocities(self._flat, self.commands, self._cmd, self._limits, ball[3], ball[4], ball[5])
        self.advance(ball_modes)

    def advance(self, ball_modes) -> None:
        """The rest of `step` once `_cmd` holds the bodies' next velocities (what `step` computes from
        the commands; a game whose own compiled call computes them calls this directly)."""
        self.touched, self.in_region, self.kicked_by = set(), set(self._overlap), -1
        cp_space = self._cp_space
        self._cmd_arr.num = 0  # the set iterator reads from the start
        _each_body(cp_space, _SET_BODIES, self._cmd_data)
        sub, steps = self._substep, self.params.substeps
        if self.frame == 0:
            self.space.step(sub)  # the wrapper validates newly added bodies once
            steps -= 1
        # Nothing is added or removed during a step here, so pymunk's bookkeeping around cpSpaceStep
        # (post-step callbacks, deferred removals) has nothing to do; calling it directly skips it.
        for _ in range(steps):
            _cp_space_step(cp_space, sub)
        self.frame += 1
        if self.kicked_recently:
            np.maximum(self.cooldown - self.params.frame_dt, 0.0, out=self.cooldown)
            self.kicked_recently = bool(self.cooldown.any())
        # The state read (kept inline: a method call per frame counts here). The kernel reads
        # robots' rows from `_flat` (the ball device never changes a robot's row).
        self._state_arr.num = 0
        _each_body(cp_space, _GET_BODIES, self._state_data)
        self.s = self._rows.tolist()
        self._array = None
        if self.in_region:
            self._ball_device(ball_modes)
        if self.on_frame is not None:
            self.on_frame()

    def _ball_device(self, modes: np.ndarray) -> None:
        """Kick or hold the ball for robots that have it in their kick region (lowest index wins)."""
        p, n = self.params, self.n_robots
        ball = self._ball._body  # cpBody setters direct: skip Body's __setattr__ hook on every set
        for i in sorted(self.in_region):
            mode = modes[i]
            if mode == BALL_KICK and self.cooldown[i] <= 0.0:
                th, _, _, vx, vy, _ = self.s[i]
                hx, hy = math.cos(th), math.sin(th)
                # The kick adds to the robot's own forward motion, like a real plunger.
                speed = p.kick_speed + max(0.0, vx * hx + vy * hy)
                _set_velocity(ball, (hx * speed, hy * speed))
                self.cooldown[i] = p.kick_cooldown
                self.kicked_recently = True
                self.kicked_by = self.last_touch = i
                self.s[n][3:5] = [hx * speed, hy * speed]
                self._array = None
                return
            if mode == BALL_HOLD:
                th, x, y, vx, vy, _ = self.s[i]
                r = self._hold_reach
                fx, fy = x + r * math.cos(th), y + r * math.sin(th)
                _set_position(ball, (fx, fy))
                _set_velocity(ball, (vx, vy))
                self.s[n][1:5] = [fx, fy, vx, vy]
                self._array = None
                self.last_touch = i
                return

    # ------------------------------------------------------------------------------ read-outs
    @property
    def ball_pos(self) -> np.ndarray:
        return self.pos[self.n_robots]

    @property
    def ball_vel(self) -> np.ndarray:
        return self.vel[self.n_robots]

    @property
    def time(self) -> float:
        return self.frame * self.params.frame_dt

    def ball_goal(self) -> int:
        """+1 if the ball is in the blue goal, -1 in the yellow goal, 0 otherwise."""
        b = self.s[self.n_robots]
        return self.field.in_goal(b[1], b[2])

    def ball_out(self) -> bool:
        """True if the ball has fully crossed a touch or goal line outside the goal mouth."""
        _, x, y, *_ = self.s[self.n_robots]
        f, r = self.field, self.params.ball_radius
        return (abs(x) > f.half_length + r or abs(y) > f.half_width + r) and self.ball_goal() == 0

    def state_vector(self) -> np.ndarray:
        """Global state: per robot (x, y, heading, vx, vy, w), then ball (x, y, vx, vy), float32."""
        n = self.n_robots
        robots = np.column_stack((self.pos[:n], self.angle[:n], self.vel[:n], self.spin[:n]))
        return np.concatenate((robots.ravel(), self.pos[n], self.vel[n])).astype(np.float32)
