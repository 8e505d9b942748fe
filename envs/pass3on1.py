"""The 3-on-1 passing game of the paper (§2–3, Fig. 2): a passer, two receivers, one interceptor.

Scene (metres, field frame of `envs.field`): the ball lies at the centre spot; the passer stands
1.2 m behind it facing +x; the left receiver at (3.0, +2.5), the right receiver at (3.0, -2.5) ("left"
and "right" as the passer sees them facing +x); the interceptor at (1.8, 0) facing the ball. Every
reset perturbs positions by up to `start_noise` m and headings by up to `start_heading_noise` rad.

Agents
    passer_0       learns (always).
    interceptor_0  scripted unless `interceptor="learning"`; while scripted its only action is 0 (follow
                   the script). The two receivers are scripted (receive: face the ball, step into its
                   path, trap it) and are not agents.

Passer actions (`passer_actions`)
    "primitive": Discrete(27), index = 9*ix + 3*iy + iw for (xd, yd, wd) = (v*(ix-1), v*(iy-1), w*(iw-1))
                 in the robot's frame, v=`primitive_speed`, w=`primitive_turn`, each held for
                 `action_repeat` frames. The kicker is always armed (the paper's automatic kicker).
    "macro":     Discrete(3): 0 turn left around the ball, 1 turn right around the ball, 2 approach the
                 ball and kick it (forward, along the line the passer lines up on); each runs
                 `macro_frames` frames. All embed ball gazing.
Interceptor actions when learning: Discrete(2): 0 block the pass way to the left receiver, 1 to the
    right one, each for `macro_frames` frames. Scripted sides: "left", "right", "random" (a new side
    every trial), "schedule" (the paper's: right for `schedule_stage` trials, left for the next
    `schedule_stage`, then random every trial). After the kick the interceptor tries to intercept.

Observation of passer_0 (float32, 15)
    0 ball visible on the normal camera (0/1)   1 ball u on the image (+1 left edge)
    2 ball v on the image (+1 top/far, -1 bottom/near)
    3 omni bearing of the ball (rad, ccw from heading)          4 omni distance of the ball (m)
    5, 6 omni bearing, distance of the interceptor
    7, 8 omni bearing, distance of the left receiver           9, 10 of the right receiver
    11 own forward speed  12 own leftward speed (m/s)          13 own turn rate (rad/s)
    14 kicker charged (0/1)
Observation of interceptor_0 (float32, 17)
    0-2 passer (visible, u, v) on the normal camera   3-5 ball (visible, u, v) on the normal camera
    6, 7 omni ball  8, 9 omni passer  10, 11 omni left receiver  12, 13 omni right receiver
    14-16 own forward, leftward speed and turn rate

Rewards: passer `reward_success` on success, `reward_failure` on failure, 0 otherwise; the
    interceptor gets the negative (zero-sum).
End: success when the ball, after the passer's kick, reaches a receiver's kick region or body;
    failure when the interceptor touches the ball or traps it; draw when the ball leaves the field,
    enters a goal, stops after the kick, or `max_time` s pass (truncation).
Info per agent: "frames" (physics frames the step advanced), "passes" (1 after the kick), "outcome"
    (at the end), "side" (the scripted interceptor's side this trial), "trial" (the trial counter).
    With `info_format="numeric"` (for torchrl's `PettingZooWrapper`) the same keys carry numbers, and
    all of them at reset and at every step: "outcome" 0 while the episode goes on, 1 success, 2
    failure, 3 draw; "side" 0 left, 1 right; "frames", "passes", "trial" ints. The default "full" is
    the text above.
Reset options: {"trial": k} sets the trial counter (for the schedule); {"side": "left"|"right"}
    forces the scripted side for this trial. Other reset keys are ignored (PettingZoo's API test
    passes arbitrary ones); construction options, by contrast, are all checked.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Literal

import numpy as np

from envs import behaviours as bh
from envs.options import parse_options
from envs.render import CYAN, GREY, MAGENTA
from envs.sensors import NormalCamera, OmniCamera, SensorNoise, Sensors
from envs.soccer_env import SoccerParallelEnv
from envs.world import BALL_FREE, BALL_HOLD, BALL_KICK, PhysicsParams, World

PASSER, INTERCEPTOR, LEFT, RIGHT = 0, 1, 2, 3
# Names of the observation entries, index by index (the docstring above documents them).
OBS_NAMES = {
    "passer_0": ("ball_visible", "ball_u", "ball_v", "ball_bearing", "ball_distance", "interceptor_bearing",
                 "interceptor_distance", "left_bearing", "left_distance", "right_bearing", "right_distance",
                 "speed_forward", "speed_left", "turn_rate", "kicker_ready"),
    "interceptor_0": ("passer_visible", "passer_u", "passer_v", "ball_visible", "ball_u", "ball_v", "ball_bearing",
                      "ball_distance", "passer_bearing", "passer_distance", "left_bearing", "left_distance",
                      "right_bearing", "right_distance", "speed_forward", "speed_left", "turn_rate"),
}
HOME = {PASSER: (-1.2, 0.0, 0.0), INTERCEPTOR: (1.8, 0.0, math.pi), LEFT: (3.0, 2.5, -2.4), RIGHT: (3.0, -2.5, 2.4)}


@dataclass(frozen=True)
class Pass3on1Options:
    passer_actions: Literal["primitive", "macro"] = "primitive"
    interceptor: Literal["right", "left", "random", "schedule", "learning"] = "random"
    schedule_stage: int = 250  # trials per fixed side in the "schedule"
    action_repeat: int = 3  # frames a primitive action is held (3 = 100 ms decisions)
    macro_frames: int = 10  # frames a macro action runs before the next decision
    max_time: float = 12.0  # seconds before a draw
    primitive_speed: float = 0.8  # m/s of a non-zero primitive xd / yd
    primitive_turn: float = 1.5  # rad/s of a non-zero primitive wd
    start_noise: float = 0.2  # m of uniform noise on start positions
    start_heading_noise: float = 0.2  # rad of uniform noise on start headings
    noise_image: float = 0.0  # sensor noise: std of image coordinates
    noise_bearing: float = 0.0  # std of omni bearings (rad)
    noise_distance: float = 0.0  # relative std of omni distances
    reward_success: float = 1.0
    reward_failure: float = -1.0
    render_mode: Literal["rgb_array", "human"] | None = None
    info_format: Literal["full", "numeric"] = "full"  # see "Info per agent" above
    # The simulator's free parameters: fixed here (class attributes, not options), options with
    # ranges in `envs.pass3on1_v1`.
    passer_speed = PhysicsParams.max_speed  # m/s, top translation speed of the passer ...
    interceptor_speed = PhysicsParams.max_speed  # ... of the interceptor
    receiver_speed = PhysicsParams.max_speed  # ... and of each receiver
    kick_speed = PhysicsParams.kick_speed  # m/s, the ball's speed right after a kick
    block_fraction = bh.BLOCK_FRACTION  # where the interceptor blocks, from the ball toward the receiver

    def validate(self) -> None:
        for name in ("schedule_stage", "action_repeat", "macro_frames"):
            if getattr(self, name) < 1:
                raise ValueError(f"option {name!r} must be >= 1")
        if self.max_time <= 0:
            raise ValueError("option 'max_time' must be > 0")


class Pass3on1Env(SoccerParallelEnv):
    possible_agents = ["passer_0", "interceptor_0"]
    OBS_NAMES = OBS_NAMES
    Options = Pass3on1Options  # a later version's options extend these
    INFO_CODES = {**SoccerParallelEnv.INFO_CODES, "side": ("left", "right")}

    def __init__(self, **options):
        self.opt = opt = parse_options(self.Options, options)
        super().__init__(opt.render_mode, opt.info_format)
        self.world = World(4, params=PhysicsParams(kick_speed=opt.kick_speed),
                           max_speeds=(opt.passer_speed, opt.interceptor_speed, opt.receiver_speed, opt.receiver_speed))
        self.sensors = Sensors(NormalCamera(), OmniCamera(),
                               SensorNoise(opt.noise_image, opt.noise_bearing, opt.noise_distance))
        self._noisy = self.sensors.noise.enabled
        self.colours = [MAGENTA, CYAN, GREY, GREY]
        self._obs_size = {agent: len(names) for agent, names in OBS_NAMES.items()}
        self._n_actions = {"passer_0": 27 if opt.passer_actions == "primitive" else 3,
                           "interceptor_0": 2 if opt.interceptor == "learning" else 1}
        self._decision_frames = opt.action_repeat if opt.passer_actions == "primitive" else opt.macro_frames
        self.trial = -1
        self.side = "right"
        self._commands = self.world.commands  # filled in place each frame: `World.step` reads it without a copy
        self._modes: list = [BALL_FREE] * 4  # a plain list: World.step reads it element by element

    # ----------------------------------------------------------------------------- episode
    def _reset_scene(self, options: dict) -> None:
        self.trial = int(options["trial"]) if "trial" in options else self.trial + 1
        rng = self._np_random
        mode = self.opt.interceptor
        if "side" in options:
            if options["side"] not in ("left", "right"):
                raise ValueError(f"reset option 'side' must be 'left' or 'right', got {options['side']!r}")
            self.side = options["side"]
        elif mode in ("left", "right"):
            self.side = mode
        elif mode == "schedule" and self.trial < 2 * self.opt.schedule_stage:
            self.side = "right" if self.trial < self.opt.schedule_stage else "left"
        else:  # random, the schedule's third stage, and (unused) learning
            self.side = "left" if rng.random() < 0.5 else "right"
        poses = np.array([HOME[i] for i in range(4)])
        n = self.opt.start_noise
        poses[:, :2] += rng.uniform(-n, n, size=(4, 2))
        poses[:, 2] += rng.uniform(-self.opt.start_heading_noise, self.opt.start_heading_noise, size=4)
        self.world.reset(poses, (0.0, 0.0))
        self.homes = poses[:, :2].copy()
        self.kicked = False
        self.outcome: str | None = None
        self._frames = 0
        self._interceptor_action = 0 if self.side == "left" else 1

    def _advance(self, actions: dict[str, int]):
        opt, w = self.opt, self.world
        passer_action = actions["passer_0"]
        if opt.interceptor == "learning":
            self._interceptor_action = actions["interceptor_0"]
        frames = 0
        limit = int(round(opt.max_time / w.params.frame_dt))
        # Before the kick a step lasts one decision period; after it, until the pass is decided.
        while self.outcome is None and (self.kicked or frames < self._decision_frames):
            self._control(passer_action)
            w.step(self._commands, self._modes)
            frames += 1
            if w.kicked_by == PASSER:
                self.kicked = True
            self.outcome = self._judge()
            if self.outcome is None and w.frame >= limit:
                self.outcome = "draw"
        self._frames = frames
        r = {"success": opt.reward_success, "failure": opt.reward_failure}.get(self.outcome, 0.0)
        rewards = {"passer_0": r, "interceptor_0": -r}
        truncated = self.outcome == "draw" and w.frame >= limit
        return rewards, self.outcome is not None and not truncated, truncated

    def _control(self, passer_action: int) -> None:
        w, opt, cmd, modes = self.world, self.opt, self._commands, self._modes
        if self.kicked:
            cmd[PASSER] = (0.0, 0.0, 0.0)
            modes[PASSER] = BALL_FREE
        elif opt.passer_actions == "primitive":
            ix, rem = divmod(passer_action, 9)
            iy, iw = divmod(rem, 3)
            cmd[PASSER] = (opt.primitive_speed * (ix - 1), opt.primitive_speed * (iy - 1), opt.primitive_turn * (iw - 1))
            modes[PASSER] = BALL_KICK
        else:
            if passer_action == 2:
                x, y = w.pos[PASSER]
                bx, by = w.ball_pos
                # Kick along the line from the passer through the ball: the turns choose that line.
                c = bh.approach_and_kick(w, PASSER, bx + 3.0 * (bx - x), by + 3.0 * (by - y))
            else:
                c = bh.turn_around_ball(w, PASSER, +1 if passer_action == 0 else -1)
            cmd[PASSER], modes[PASSER] = c[:3], c[3]
        if self.kicked:
            c = bh.intercept(w, INTERCEPTOR)
        else:
            target = LEFT if self._interceptor_action == 0 else RIGHT
            c = bh.block_pass_way(w, INTERCEPTOR, *bh.xy(w, target), opt.block_fraction)
        cmd[INTERCEPTOR], modes[INTERCEPTOR] = c[:3], BALL_HOLD
        for r in (LEFT, RIGHT):
            c = bh.receive(w, r, *self.homes[r])
            cmd[r], modes[r] = c[:3], c[3]

    def _judge(self) -> str | None:
        w = self.world
        contact = w.touched | w.in_region
        if INTERCEPTOR in contact:
            return "failure"
        if self.kicked and (LEFT in contact or RIGHT in contact):
            return "success"
        if w.ball_out() or w.ball_goal() != 0:
            return "draw"
        if self.kicked and float(np.hypot(*w.ball_vel)) < 0.05:
            return "draw"
        return None

    # ------------------------------------------------------------------------ observations
    def _observe(self, agent: str) -> np.ndarray:
        w, sen = self.world, self.sensors
        rng = self._np_random if self._noisy else None
        pose = lambda i: (float(w.pos[i, 0]), float(w.pos[i, 1]), float(w.angle[i]))  # noqa: E731
        ball = (float(w.ball_pos[0]), float(w.ball_pos[1]))
        out: list[float] = []
        if agent == "passer_0":
            me = pose(PASSER)
            sen.normal(out, me, ball, rng)
            for target in (ball, w.pos[INTERCEPTOR], w.pos[LEFT], w.pos[RIGHT]):
                sen.omni(out, me, target, rng)
            out += self._odometry(PASSER)
            out.append(1.0 if w.cooldown[PASSER] <= 0.0 else 0.0)
        else:
            me = pose(INTERCEPTOR)
            sen.normal(out, me, w.pos[PASSER], rng)
            sen.normal(out, me, ball, rng)
            for target in (ball, w.pos[PASSER], w.pos[LEFT], w.pos[RIGHT]):
                sen.omni(out, me, target, rng)
            out += self._odometry(INTERCEPTOR)
        return np.asarray(out, dtype=np.float32)

    def _odometry(self, i: int) -> tuple[float, float, float]:
        w = self.world
        c, s = math.cos(w.angle[i]), math.sin(w.angle[i])
        vx, vy = w.vel[i]
        return c * vx + s * vy, -s * vx + c * vy, float(w.spin[i])

    def _info(self, agent: str) -> dict:
        info = {"frames": self._frames, "passes": int(self.kicked), "side": self.side, "trial": self.trial}
        if self.outcome is not None:
            info["outcome"] = self.outcome
        return info

    def _caption(self) -> str:
        return f"3-on-1  trial {self.trial}  t={self.world.time:4.1f}s  interceptor: {self.side}"


def parallel_env(**options) -> Pass3on1Env:
    """The 3-on-1 game as a PettingZoo ParallelEnv; see the module docstring for options."""
    return Pass3on1Env(**options)
