"""The 5-on-4 game of the paper (§4.1, Fig. 12): five attackers pass and shoot against four defenders.

Field frame of `envs.field`: the offence (magenta) attacks the blue goal at +x; the defence (cyan)
defends it. Robots 0-4 are the offence, 5-8 the defence (body 9 is the ball).

Scene: robots start at random poses (uniform headings), seeded, at least `min_separation` m apart
and `start_inset` m inside the lines: the offence in its own half (x < -`start_gap`), the defence in
the other (x > `start_gap`), outside the centre circle and outside its (padded) penalty area. The
ball lies at the ball device of a random offence player, which is therefore the first passer.

Agents
    offense_0..4  Discrete(5) each. The passer, the offence player nearest to the ball when a decision
                  is due, decides: only its action is applied; the others' actions are validated and
                  ignored (`infos[agent]["passer"]` is True for the deciding one).
    defense_0..3  Discrete(1): scripted (their action 0 is ignored).

Passer actions (macro actions, each a closed-loop behaviour with ball gazing)
    0..3  pass to receiver 1..4: with the ball held, turn on the spot carrying it and kick toward the
          receiver's position led by its velocity × flight time × `pass_lead` (flight time = distance /
          kick speed); without it, approach the ball and kick.
    4     dribble-shoot: dribble (ball device holding) toward the blue goal's centre until within
          `shoot_distance` m of it, or until a defender comes within `dribble_stop_distance` m while
          the goal is within `shot_range` m (farther out a pressed dribbler keeps dribbling; set
          `shot_range` to inf to shoot whenever pressed), then shoot at the open part of the mouth:
          of 5 points spread between the posts, the one whose shot line passes farthest from every
          other robot, turned about the shooter by an aim error drawn from N(0, `shot_noise`²) rad
          (so long shots miss more often, as a real kicker's would).
          Why `shot_range`: the scripted defence never guards the goal, so shots from anywhere
          make random play score far above the paper's 2 % (docs/reproduction.md has the figures).
Receiver order (`receiver_order`, fixed at each decision, the same in the observation, the action
    and `infos[agent]["receivers"]`): "bearing" (default) = by bearing from the player's heading,
    clockwise-most first: receiver 1 is the one most to its right, receiver 4 most to its left;
    "distance" = nearest first. Every offence agent's teammates are ordered as if it were the passer.

Scripted players (targets replanned every `script_period` frames; commands every frame)
    Passer after its kick: pass-and-go, running toward the goal for `pass_and_go_time` s (stopping
        2 m short), ball device off; then it is a receiver.
    Receivers face the ball and keep a rectangle formation: the corners of a `formation_length` (x) ×
        `formation_width` (y) m rectangle centred `formation_shift` m goal-side of the ball, shifted
        as a whole to stay `start_inset` m inside the lines; so each receiver keeps the rectangle's
        side lengths to its nearest teammates and the passer stands in the middle. Corners are
        assigned by least total squared travel; while the passer has the ball, a receiver whose way
        to its corner passes within 1 m of the ball goes round it (`formation.detour`). While a
        pass rolls their ball device holds (traps) a ball reaching their kick region, and the
        receiver it was kicked to goes for it (steps into its path, `behaviours.receive`);
        otherwise (the passer has the ball, or a shot rolls) it is off, so they neither take the
        ball off the passer nor catch their own team's shot. When the ball rolls with no passer and
        all five are free, the one nearest to it goes for it.
    Defence: the member nearest to the passer (to the ball while it rolls after a kick) intercepts
        the ball (`behaviours.intercept_point`: the earliest reachable point of its rolling path, the
        ball itself when slow); each other member blocks a receiver, standing `mark_gap` m from it on
        the line to the blue goal; pairs are made nearest first, one defender per receiver. For the
        first `penalty_ban_time` s of an episode (set it >= `max_time` for the whole episode) no
        defender target lies inside the penalty area grown by a robot radius (targets are moved to
        its nearest edge) and no defender's way cuts through it (it goes round by the front corner,
        `formation.around_area`); only a push by another robot can move one in. Defenders' devices
        hold the ball, which counts as an interception anyway.

Decisions are semi-Markov: a `step` runs physics frames until the next decision is due or the episode
ends. A decision is due when (a) after a kick an offence player traps the ball in its kick region
(a pass received: the receiver now holds the ball and is the passer), (b) the kicked ball rolls
slower than `loose_speed` m/s unclaimed (the attacker nearest to it is the next passer), or (c)
`decision_time` s pass before the passer kicks (a dribble that goes on, a kick that does not come
off). After a kick the step lasts until the ball is trapped, slows down, or the episode ends, so
every step is bounded by `decision_time` plus the ball's roll (and by `max_time`).

Observation of offense_i (float32, 36; egocentric; bearings rad ccw from the heading in (-pi, pi],
distances m clipped to the omni camera's 12 m; names in `OBS_NAMES` / `observation_names(agent)`)
    0 is the passer (1/0)
    1 ball visible on the normal camera (1/0)   2 ball u on the image (+1 left edge)
    3 ball v on the image (+1 top/far, -1 bottom/near)          4, 5 omni ball bearing, distance
    6..13  omni bearing, distance of receivers 1..4 (teammates in receiver order)
    14..21 omni bearing, distance of the 4 defenders, nearest first
    22, 23 blue goal centre (attacked)   24, 25 its left post (y=+1)   26, 27 its right post (y=-1)
    28, 29 yellow goal centre (own goal)
    30 own forward speed  31 own leftward speed (m/s)  32 own turn rate (rad/s)
    33 ball at own ball device (1/0)    34 kicker charged (1/0)    35 time left in the episode (s)
Observation of defense_j (float32, 31)
    0 is the interceptor (1/0)   1..3 ball (visible, u, v) on the normal camera   4, 5 omni ball
    6, 7 omni passer (the player deciding next)   8..15 the other 4 attackers, nearest first
    16..21 the 3 defence teammates, nearest first
    22, 23 blue goal centre (own goal)   24, 25 yellow goal centre
    26..28 own forward, leftward speed and turn rate   29 penalty-area ban active (1/0)   30 time left

Rewards (to every offence agent; defence agents get the negative, or 0 with `defense_reward="zero"`),
    one per step, the first that applies: `reward_goal` (+10) ball in the blue goal (success, ends);
    `reward_interception` (-1) a defender touched or trapped the ball (failure, ends); 0 for a draw;
    `reward_pass` (0.1) a pass completed during the step (the ball trapped by a teammate of the
    kicker); `reward_dribble` (0.05) the step's action was dribble-shoot; 0 otherwise. The paper's
    pass and dribble values were lost from its text; these small defaults are our choice.
End: success = ball in the blue goal; failure = a defender touches or traps the ball; draw = ball
    out of the field (over a line outside the blue goal's mouth, or into the yellow goal)
    (termination) or `max_time` s pass (truncation).
Info per agent: "frames" (physics frames the step advanced), "passes" (completed passes so far),
    "passer" (True for the agent deciding next), "event" (why the step ended: "start" after reset,
    "received", "loose", "time_cap", "goal", "interception", "out", "timeout"), "trial", "outcome" (at
    the end); offence agents also "receivers" (teammates' agent names in receiver order), defence
    agents "role" ("intercept" or "block").
    With `info_format="numeric"` (for torchrl's `PettingZooWrapper`) the same keys carry numbers, and
    all of them at reset and at every step: "outcome" 0 while the episode goes on, 1 success, 2
    failure, 3 draw; "event" 0 start, 1 received, 2 loose, 3 time_cap, 4 goal, 5 interception, 6 out,
    7 timeout; "role" 0 intercept, 1 block; "receivers" int64 (4,), the teammates' indices i of
    offense_i; "passer" a bool; "frames", "passes", "trial" ints. The default "full" is the text above.
Reset options: {"trial": k} sets the trial counter; {"scene": {"offense": 5 × (x, y, heading),
    "defense": 4 × (x, y, heading), "ball": (x, y), "ball_vel": (vx, vy) (optional)}} places everything
    (scripted test situations). Other reset keys are ignored (PettingZoo's API test passes arbitrary
    ones); construction options, by contrast, are all checked.

Speed: formation slots, defence roles, marking pairs and the interception point are replanned every
`script_period` frames (default 3: 10 Hz) and right after every kick; observations are computed only
at decisions. Each of these, and each frame's commands, is one compiled call (`envs.kernels_offense`) on the
world's state array, bit-for-bit the plain-float Python it replaced (`envs.behaviours`,
`envs.formation`, `envs.sensors`: still the reference, and what the 3-on-1 game runs).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Literal

import numpy as np

from envs import behaviours as bh
from envs.formation import PERM_COUNTS, PERM_TABLE, open_goal_point, teammate_order
from envs import kernels_offense as kof
from envs.options import parse_options
from envs.render import CYAN, MAGENTA
from envs.sensors import NormalCamera, OmniCamera, SensorNoise, Sensors
from envs.soccer_env import SoccerParallelEnv
from envs.world import BALL_FREE, BALL_HOLD, PhysicsParams, World

N_OFF, N_DEF = 5, 4
OFF = tuple(range(N_OFF))
DEF = tuple(range(N_OFF, N_OFF + N_DEF))
BALL = N_OFF + N_DEF
DRIBBLE_SHOOT = 4
# Why a step ended, in the numeric infos' code order.
EVENTS = ("start", "received", "loose", "time_cap", "goal", "interception", "out", "timeout")
OFFENCE_AGENTS = [f"offense_{i}" for i in range(N_OFF)]
DEFENCE_AGENTS = [f"defense_{j}" for j in range(N_DEF)]
AGENT_BODY = {**{a: i for i, a in enumerate(OFFENCE_AGENTS)}, **{a: N_OFF + j for j, a in enumerate(DEFENCE_AGENTS)}}
BODY_AGENT = {i: a for a, i in AGENT_BODY.items()}


def _pairs(prefix: str, n: int) -> tuple[str, ...]:
    return tuple(f"{prefix}{k}_{q}" for k in range(1, n + 1) for q in ("bearing", "distance"))


_BALL_OBS = ("ball_visible", "ball_u", "ball_v", "ball_bearing", "ball_distance")
_ODOMETRY = ("speed_forward", "speed_left", "turn_rate")
# Names of the observation entries, index by index (the docstring above documents them), per team ...
TEAM_OBS_NAMES = {
    "offense": ("is_passer",) + _BALL_OBS + _pairs("receiver", 4) + _pairs("defender", 4)
    + ("goal_bearing", "goal_distance", "goal_left_post_bearing", "goal_left_post_distance",
       "goal_right_post_bearing", "goal_right_post_distance", "own_goal_bearing", "own_goal_distance")
    + _ODOMETRY + ("has_ball", "kicker_ready", "time_left"),
    "defense": ("is_interceptor",) + _BALL_OBS + ("passer_bearing", "passer_distance") + _pairs("attacker", 4)
    + _pairs("teammate", 3) + ("own_goal_bearing", "own_goal_distance", "other_goal_bearing", "other_goal_distance")
    + _ODOMETRY + ("penalty_ban", "time_left"),
}
# ... and per agent, as `SoccerParallelEnv.observation_names` reads them.
OBS_NAMES = {a: TEAM_OBS_NAMES["offense" if a in OFFENCE_AGENTS else "defense"] for a in AGENT_BODY}


@dataclass(frozen=True)
class Offense5on4Options:
    max_time: float = 30.0  # seconds before a draw (truncation)
    decision_time: float = 4.0  # cap on a decision before the passer's kick (then the next decision)
    receiver_order: Literal["bearing", "distance"] = "bearing"
    formation_length: float = 5.0  # m, receivers' rectangle along x ...
    formation_width: float = 6.0  # ... and along y
    formation_shift: float = 1.0  # m, rectangle centre goal-side of the ball
    script_period: int = 3  # frames between replans of slots, roles, marks, interception point
    pass_and_go_time: float = 2.0  # s the passer runs toward the goal after its kick
    pass_lead: float = 1.0  # lead of a pass: receiver velocity × flight time × this
    shoot_distance: float = 4.0  # m from the goal centre at which a dribble turns into a shot
    dribble_stop_distance: float = 1.5  # m: a defender this close to the dribbler makes it shoot
    shot_noise: float = 0.08  # rad, std of a shot's aim error (drawn once per shot, seeded)
    shot_range: float = 10.0  # m: a pressed dribbler farther than this from the goal keeps dribbling
    penalty_ban_time: float = 10.0  # s from the start during which defenders keep out of the penalty area
    mark_gap: float = 0.8  # m between a blocking defender and its receiver
    loose_speed: float = 0.3  # m/s below which an unclaimed kicked ball means the next decision
    start_gap: float = 0.5  # m each team keeps from the half-way line at the start
    start_inset: float = 1.0  # m robots start (and formation slots stay) inside the lines
    min_separation: float = 1.0  # m between robots at the start
    noise_image: float = 0.0  # sensor noise: std of image coordinates
    noise_bearing: float = 0.0  # std of omni bearings (rad)
    noise_distance: float = 0.0  # relative std of omni distances
    reward_goal: float = 10.0
    reward_interception: float = -1.0
    reward_pass: float = 0.1
    reward_dribble: float = 0.05
    defense_reward: Literal["negative", "zero"] = "negative"
    render_mode: Literal["rgb_array", "human"] | None = None
    info_format: Literal["full", "numeric"] = "full"  # see "Info per agent" above
    # The simulator's free parameters: fixed here (class attributes, not options), options with
    # ranges in `envs.offense5on4_v1` (which also adds the "clear_line" rule and its `clear_line_gap`).
    offense_speed = PhysicsParams.max_speed  # m/s, top translation speed of the attackers ...
    defense_speed = PhysicsParams.max_speed  # ... and of the defenders
    dribble_speed_ratio = bh.DRIBBLE_SPEED_RATIO  # a dribbler's speed over its top speed
    kick_speed = PhysicsParams.kick_speed  # m/s, the ball's speed right after a kick
    shot_rule = "range"  # a pressed dribbler within `shot_range` shoots

    def validate(self) -> None:
        for name in ("max_time", "decision_time", "formation_length", "formation_width", "loose_speed"):
            if getattr(self, name) <= 0:
                raise ValueError(f"option {name!r} must be > 0")
        for name in ("pass_and_go_time", "shoot_distance", "dribble_stop_distance", "penalty_ban_time",
                     "mark_gap", "start_gap", "min_separation", "pass_lead", "shot_noise", "shot_range"):
            if getattr(self, name) is not None and getattr(self, name) < 0:  # v1's shot_range may be None
                raise ValueError(f"option {name!r} must be >= 0")
        if self.script_period < 1:
            raise ValueError("option 'script_period' must be >= 1")
        if not 0.5 <= self.start_inset <= 3.0:
            raise ValueError("option 'start_inset' must be in [0.5, 3]")


class Offense5on4Env(SoccerParallelEnv):
    possible_agents = OFFENCE_AGENTS + DEFENCE_AGENTS
    OBS_NAMES = OBS_NAMES
    Options = Offense5on4Options  # a later version's options extend these
    INFO_CODES = {**SoccerParallelEnv.INFO_CODES, "event": EVENTS, "role": ("intercept", "block")}

    def __init__(self, **options):
        self.opt = opt = parse_options(self.Options, options)
        super().__init__(opt.render_mode, opt.info_format)
        self.world = w = World(N_OFF + N_DEF, params=PhysicsParams(kick_speed=opt.kick_speed),
                               max_speeds=(opt.offense_speed,) * N_OFF + (opt.defense_speed,) * N_DEF)
        self.sensors = Sensors(NormalCamera(), OmniCamera(),
                               SensorNoise(opt.noise_image, opt.noise_bearing, opt.noise_distance))
        self._noisy = self.sensors.noise.enabled
        self.colours = [MAGENTA] * N_OFF + [CYAN] * N_DEF
        self._obs_size = {a: len(names) for a, names in OBS_NAMES.items()}
        self._n_actions = {a: 5 if a in OFFENCE_AGENTS else 1 for a in self.possible_agents}
        dt = w.params.frame_dt
        frames = lambda s: int(round(s / dt))  # noqa: E731
        self._limit = frames(opt.max_time)
        self._cap = max(1, frames(opt.decision_time))
        self._go_frames = frames(opt.pass_and_go_time)
        self._ban_frames = frames(opt.penalty_ban_time)
        f, pad = w.field, w.params.robot_radius  # the padded penalty area's bounding box
        self._ban_x, self._ban_y = f.half_length - f.penalty_depth - pad, f.penalty_width / 2.0 + pad
        self._half_length, self._half_width = f.half_length, f.half_width
        self._loose2 = opt.loose_speed ** 2
        self.trial = -1
        self._cmd = w.commands  # filled in place each frame: `World.step` reads it without a copy
        # The arrays `kernels_offense.offense_frame` takes, packed (see there); these are views of them.
        self._ints, self._floats = np.zeros(kof.INT_N, dtype=np.int64), np.zeros(kof.FLOAT_N)
        self._modes = self._ints[kof.INT_MODES:kof.INT_GO]  # written by the kernel
        self._modes[:] = BALL_FREE
        self._go_until = self._ints[kof.INT_GO:kof.INT_MARKS]  # frame until which each attacker does pass-and-go
        self._marks = self._ints[kof.INT_MARKS:kof.INT_PASSER].reshape(N_DEF - 1, 2)  # (blocker, receiver) rows
        self._slot_xy = self._floats[kof.FLOAT_SLOTS:kof.FLOAT_K].reshape(N_OFF, 2)  # each attacker's formation target
        self._limits = self._floats[kof.FLOAT_LIMITS:kof.FLOAT_AIM]  # `World`'s, copied at each reset
        k = self._floats[kof.FLOAT_K:kof.FLOAT_LIMITS]  # constants of `kernels_offense.offense_commands`
        k[[kof.K_VMAX, kof.K_POS_GAIN, kof.K_TURN_GAIN, kof.K_GX, kof.K_STOP, kof.K_GAP]] = (
            opt.offense_speed, bh.POS_GAIN, bh.TURN_GAIN, f.half_length, 2.0, opt.mark_gap)
        k[[kof.K_X_IN, kof.K_Y_IN, kof.K_DEPTH_PAD, kof.K_HALF_LENGTH, kof.K_PAD]] = (
            self._ban_x, self._ban_y, f.penalty_depth + pad, f.half_length, pad)
        reach = w.params.robot_radius + w.params.ball_radius
        k[[kof.K_REACH, kof.K_HOLDING, kof.K_KICK_SPEED, kof.K_PASS_LEAD, kof.K_SHOOT_DISTANCE, kof.K_SHOT_RANGE,
           kof.K_PRESS2]] = (reach, reach + 0.05, w.params.kick_speed, opt.pass_lead, opt.shoot_distance,
                            math.inf if opt.shot_range is None else opt.shot_range, opt.dribble_stop_distance ** 2)
        clear_line = opt.shot_rule == "clear_line"
        k[[kof.K_VMAX_DEF, kof.K_DRIBBLE, kof.K_SHOT_RULE, kof.K_CLEAR_GAP, kof.K_GOAL_HALF]] = (
            opt.defense_speed, opt.dribble_speed_ratio, float(clear_line), opt.clear_line_gap if clear_line else 0.0,
            f.goal_width / 2.0)
        self._k = k
        cam, omni = self.sensors.normal_camera, self.sensors.omni_camera
        ko = np.zeros(kof.O_N)  # constants of `kernels_offense.offense_observations`, as `sensors` computes them
        ko[[kof.O_NORMAL_RANGE, kof.O_HALF_HFOV, kof.O_HALF_VFOV, kof.O_PITCH, kof.O_HEIGHT, kof.O_OMNI_RANGE]] = (
            cam.max_range, cam.hfov / 2.0, cam.vfov / 2.0, cam.pitch, cam.height, omni.max_range)
        ko[[kof.O_HX, kof.O_GW, kof.O_REACH]] = (
            f.half_length, f.goal_width / 2.0, w.params.robot_radius + w.params.ball_radius + 0.05)
        self._ko = ko
        self._order_rows = np.zeros((N_OFF, N_OFF - 1), dtype=np.int64)
        kp = np.zeros(kof.P_N)  # constants of `kernels_offense.offense_plan`, as `formation.rectangle_slots` has them
        hl, hw = opt.formation_length / 2.0, opt.formation_width / 2.0
        kp[[kof.P_SHIFT, kof.P_HL, kof.P_HW, kof.P_MX, kof.P_MY]] = (
            opt.formation_shift, hl, hw, max(0.0, f.half_length - opt.start_inset - hl),
            max(0.0, f.half_width - opt.start_inset - hw))
        kp[[kof.P_DECEL, kof.P_VMAX, kof.P_RADIUS]] = (w.params.ball_rolling_decel, opt.defense_speed, pad)
        self._kp = kp
        self._icpt_xy = self._floats[kof.FLOAT_ICPT:kof.FLOAT_N]

    # ----------------------------------------------------------------------------- episode
    def _reset_scene(self, options: dict) -> None:
        self.trial = int(options["trial"]) if "trial" in options else self.trial + 1
        if "scene" in options:
            poses, ball, ball_vel = self._scene_from(options["scene"])
        else:
            poses, ball, ball_vel = self._random_scene()
        self.world.reset(poses, ball, ball_vel)
        self._limits[:] = self.world._limits
        self.outcome: str | None = None
        self.event = "start"
        self.passes = 0
        self._frames = 0
        self._go_until[:] = 0
        self._slot_xy[:] = 0.0
        self._marks[:] = 0
        self._begin_decision()

    @property
    def _slot(self) -> list[tuple[float, float]]:
        return [tuple(r) for r in self._slot_xy.tolist()]

    def _scene_from(self, scene: dict):
        try:
            off = np.asarray(scene["offense"], dtype=float)
            dfn = np.asarray(scene["defense"], dtype=float)
            ball = tuple(float(v) for v in scene["ball"])
            ball_vel = tuple(float(v) for v in scene.get("ball_vel", (0.0, 0.0)))
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"reset option 'scene' needs 'offense', 'defense' and 'ball': {e}") from None
        if off.shape != (N_OFF, 3) or dfn.shape != (N_DEF, 3) or len(ball) != 2 or len(ball_vel) != 2:
            raise ValueError("reset option 'scene': 'offense' is 5 × (x, y, heading), 'defense' 4 × (x, y, "
                             "heading), 'ball' and 'ball_vel' (x, y)")
        return np.vstack((off, dfn)), ball, ball_vel

    def _random_scene(self):
        opt, f, rng = self.opt, self.world.field, self._np_random
        r = self.world.params.robot_radius
        placed: list[tuple[float, float]] = []

        def sample(x_lo: float, x_hi: float, ok) -> tuple[float, float]:
            y_hi = f.half_width - opt.start_inset
            for _ in range(10000):
                x, y = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(-y_hi, y_hi))
                if ok(x, y) and all((x - px) ** 2 + (y - py) ** 2 >= opt.min_separation ** 2 for px, py in placed):
                    placed.append((x, y))
                    return x, y
            raise RuntimeError("could not place the robots: lower 'min_separation'")

        x_max = f.half_length - opt.start_inset
        for _ in OFF:
            sample(-x_max, -opt.start_gap, lambda x, y: True)
        keep_out = f.centre_radius + r
        for _ in DEF:
            sample(opt.start_gap, x_max,
                   lambda x, y: math.hypot(x, y) >= keep_out and not f.in_penalty_area(x, y, 1, r))
        headings = rng.uniform(-math.pi, math.pi, size=len(placed))
        poses = np.column_stack((np.array(placed), headings))
        holder = int(rng.integers(N_OFF))
        p = self.world.params
        reach = p.robot_radius + p.ball_radius + 0.01
        x, y, th = poses[holder]
        return poses, (x + reach * math.cos(th), y + reach * math.sin(th)), (0.0, 0.0)

    def _begin_decision(self) -> None:
        """A decision is due: the attacker nearest to the ball is the passer; receivers are ordered."""
        s = self.world.s
        bx, by = s[BALL][1], s[BALL][2]
        self.passer = min(OFF, key=lambda i: ((s[i][1] - bx) ** 2 + (s[i][2] - by) ** 2, i))
        self.decider = self.passer
        self._orders = {i: teammate_order(s, i, [j for j in OFF if j != i], self.opt.receiver_order) for i in OFF}
        self._order_rows[:] = [self._orders[i] for i in OFF]
        self.kicker = -1
        self.shot = False  # the kick in flight is a shot (not a pass)
        self.shooting = False  # dribble-shoot has turned into shooting
        self._decision_start = self.world.frame
        self._plan()

    def _advance(self, actions: dict[str, int]):
        opt, w = self.opt, self.world
        self.action = a = actions[BODY_AGENT[self.passer]]
        self._receiver = self._orders[self.passer][a] if a < DRIBBLE_SHOOT else -1
        self._sync_macro()
        frames = 0
        passed = False
        event = None
        while event is None:
            if w.frame >= self._next_plan:
                self._plan()
            self._control()
            w.advance(self._modes)
            frames += 1
            if self.passer >= 0 and w.kicked_by == self.passer:
                self.kicker, self.shot = self.passer, a == DRIBBLE_SHOOT
                self._go_until[self.passer] = w.frame + self._go_frames
                self.passer = -1
                self._next_plan = w.frame
                self._sync_macro()
            event = self._judge()
            if event == "received" and self.kicker >= 0 and not self.shot and self._holder != self.kicker:
                passed = True
        self._frames = frames
        self.event = event
        self.outcome = {"goal": "success", "interception": "failure", "out": "draw", "timeout": "draw"}.get(event)
        if self.outcome is not None:
            r = {"success": opt.reward_goal, "failure": opt.reward_interception}.get(self.outcome, 0.0)
        elif passed:
            self.passes += 1
            r = opt.reward_pass
        else:
            r = opt.reward_dribble if a == DRIBBLE_SHOOT else 0.0
        if self.outcome is None:
            self._begin_decision()
        rd = -r if opt.defense_reward == "negative" else 0.0
        rewards = {ag: (r if ag in OFFENCE_AGENTS else rd) for ag in self.agents}
        truncated = event == "timeout"
        return rewards, self.outcome is not None and not truncated, truncated

    # ----------------------------------------------------------------------------- scripts
    def _plan(self) -> None:
        """Replan the scripted players' targets: formation slots, defence roles, marks, interception
        (compiled: `kernels_offense.offense_plan`)."""
        w = self.world
        _, bx, by, bvx, bvy, _ = w.s[BALL]
        self.interceptor = kof.offense_plan(w._flat, self._slot_xy, self._marks, self._icpt_xy, self._go_until,
                                           PERM_TABLE, PERM_COUNTS, self._kp, self.passer, w.frame, bx, by, bvx,
                                           bvy, 2.0)
        self._icpt = self._icpt_xy.tolist()
        self._ints[kof.INT_ICPT] = self.interceptor
        self._next_plan = w.frame + self.opt.script_period

    def _sync_macro(self) -> None:
        """Write what `kernels_offense.offense_frame` reads of the passer's macro action and the kick
        in flight into its packed arrays (at a decision, a kick and a dribble turning into a shot)."""
        ints, P = self._ints, self.passer
        passing = self.kicker >= 0 and not self.shot
        if P < 0 or self.action < DRIBBLE_SHOOT:  # a pass to the receiver (or no passer)
            kind, aim = 0, (0.0, 0.0)
        elif not self.shooting:  # dribble toward the blue goal's centre
            kind, aim = 1, (self.world.field.half_length, 0.0)
        else:
            kind, aim = 2, self._aim
        ints[kof.INT_PASSER], ints[kof.INT_KIND], ints[kof.INT_R] = P, kind, self._receiver if kind == 0 else -1
        ints[kof.INT_CATCHER], ints[kof.INT_IDLE] = (self._receiver, BALL_HOLD) if passing else (-1, BALL_FREE)
        self._floats[kof.FLOAT_AIM:kof.FLOAT_ICPT] = aim

    def _control(self) -> None:
        """This frame's commands and ball-device modes for all nine robots, the passer's macro action
        and the scripted players', and the next body velocities, in one compiled call
        (`kernels_offense.offense_frame`; what changes only at a decision, a kick or a replan is in its
        arrays already)."""
        w = self.world
        P = self.passer
        _, bx, by, bvx, bvy, bw = w.s[BALL]
        region, touch, ban = P in w.in_region, w.last_touch == P, w.frame < self._ban_frames
        if kof.offense_frame(w._flat, self._cmd, w._cmd, self._ints, self._floats, region, touch, w.frame, ban, bx, by,
                             bvx, bvy, bw, 2.0) < 0:
            self._aim_shot()
            self._sync_macro()
            kof.offense_frame(w._flat, self._cmd, w._cmd, self._ints, self._floats, False, False, w.frame, ban, bx, by,
                              bvx, bvy, bw, 2.0)

    def _aim_shot(self) -> None:
        """Dribble-shoot turns into shooting: aim at the open part of the mouth, turned by the aim error."""
        w, P = self.world, self.passer
        self.shooting = True
        s, opt = w.s, self.opt
        px, py = s[P][1], s[P][2]
        others = [(s[j][1], s[j][2]) for j in range(w.n_robots) if j != P]
        ax, ay = open_goal_point(w.field, px, py, others)
        err = float(self._np_random.normal(0.0, opt.shot_noise)) if opt.shot_noise > 0.0 else 0.0
        c, sn = math.cos(err), math.sin(err)  # aim error: the aim point turned about the shooter
        self._aim = (px + c * (ax - px) - sn * (ay - py), py + sn * (ax - px) + c * (ay - py))

    def _judge(self) -> str | None:
        """What the last frame means: an end, a reason for the next decision, or None (go on)."""
        w = self.world
        touched, region = w.touched, w.in_region
        if touched or region:
            for d in DEF:
                if d in touched or d in region:
                    return "interception"
        _, bx, by, vx, vy, _ = w.s[BALL]
        if abs(bx) > self._half_length or abs(by) > self._half_width:  # over a line: the rare case
            goal = w.ball_goal()
            if goal == 1:
                return "goal"
            if goal == -1 or w.ball_out():
                return "out"
        if region and self.kicker >= 0:  # before the kick only the passer's device is on
            for j in sorted(region):
                if j < N_OFF and self._modes[j] == BALL_HOLD:
                    self._holder = j
                    return "received"
        if w.frame >= self._limit:
            return "timeout"
        if self.kicker >= 0:
            if vx * vx + vy * vy < self._loose2:
                return "loose"
        elif w.frame - self._decision_start >= self._cap:
            return "time_cap"
        return None

    # ------------------------------------------------------------------------ observations
    def _observe_all(self) -> dict[str, np.ndarray]:
        """All nine observations in one compiled call (`kernels_offense.offense_observations`), rows of one fresh
        array; with sensor noise (random draws in agent order) through `_observe`."""
        if self._noisy:
            return super()._observe_all()
        w = self.world
        s = w.s
        out = np.zeros((N_OFF + N_DEF, len(TEAM_OBS_NAMES["offense"])))
        kof.offense_observations(w._flat, out, self._order_rows, w.cooldown, self._ko, s[BALL][1], s[BALL][2],
                                self.decider, self.interceptor, self.outcome is None,
                                1.0 if w.frame < self._ban_frames else 0.0, max(0.0, self.opt.max_time - w.time), 2.0)
        out = out.astype(np.float32)  # round to nearest, as np.asarray(list, float32) did
        size = self._obs_size
        return {a: out[AGENT_BODY[a], :size[a]] for a in self.agents}

    def _observe(self, agent: str) -> np.ndarray:
        w, sen, f = self.world, self.sensors, self.world.field
        s = w.s
        rng = self._np_random if self._noisy else None
        i = AGENT_BODY[agent]
        me = (s[i][1], s[i][2], s[i][0])
        ball = (s[BALL][1], s[BALL][2])
        def near(bodies):  # nearest first, ties to the lower index
            return sorted(bodies, key=lambda j: ((s[j][1] - me[0]) ** 2 + (s[j][2] - me[1]) ** 2, j))

        hx, gw = f.half_length, f.goal_width / 2.0
        out: list[float] = []
        if i < N_OFF:
            out.append(1.0 if i == self.decider and self.outcome is None else 0.0)
            sen.normal(out, me, ball, rng)
            sen.omni(out, me, ball, rng)
            for j in self._orders[i] + near(DEF):
                sen.omni(out, me, (s[j][1], s[j][2]), rng)
            for target in ((hx, 0.0), (hx, gw), (hx, -gw), (-hx, 0.0)):
                sen.omni(out, me, target, rng)
            out += self._odometry(i)
            out += (1.0 if bh.has_ball(w, i) else 0.0, 1.0 if w.cooldown[i] <= 0.0 else 0.0)
        else:
            out.append(1.0 if i == self.interceptor else 0.0)
            sen.normal(out, me, ball, rng)
            sen.omni(out, me, ball, rng)
            P = self.decider
            for j in [P] + near([o for o in OFF if o != P]) + near([d for d in DEF if d != i]):
                sen.omni(out, me, (s[j][1], s[j][2]), rng)
            for target in ((hx, 0.0), (-hx, 0.0)):
                sen.omni(out, me, target, rng)
            out += self._odometry(i)
            out.append(1.0 if w.frame < self._ban_frames else 0.0)
        out.append(max(0.0, self.opt.max_time - w.time))
        return np.asarray(out, dtype=np.float32)

    def _odometry(self, i: int) -> tuple[float, float, float]:
        th, _, _, vx, vy, spin = self.world.s[i]
        c, sn = math.cos(th), math.sin(th)
        return c * vx + sn * vy, -sn * vx + c * vy, spin

    def _info(self, agent: str) -> dict:
        i = AGENT_BODY[agent]
        info = {"frames": self._frames, "passes": self.passes, "passer": i == self.decider and self.outcome is None,
                "event": self.event, "trial": self.trial}
        if i < N_OFF:
            info["receivers"] = [BODY_AGENT[j] for j in self._orders[i]]
        else:
            info["role"] = "intercept" if i == self.interceptor else "block"
        if self.outcome is not None:
            info["outcome"] = self.outcome
        return info

    def _caption(self) -> str:
        return f"5-on-4  trial {self.trial}  t={self.world.time:4.1f}s  passes {self.passes}"


def parallel_env(**options) -> Offense5on4Env:
    """The 5-on-4 game as a PettingZoo ParallelEnv; see the module docstring for options."""
    return Offense5on4Env(**options)
