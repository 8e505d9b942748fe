"""The two-layer system of the paper's §4 on the 5-on-4 game: behaviour modules, receivers' state value
estimation, a Q-learning gate on top, tables circulated among the five attackers after each episode.

Lower layer (given a priori, ``pretrain``): three ``mas.LearningModule`` s, each over its own small
egocentric state binned from the features of ``mas.estimation`` (the observation of one attacker):

    pass     (distance to the receiver | pass-line clearance | the receiver's marker distance |
             pressure: nearest defender to me), 81 states                                       1 action
    shoot    (goal distance | shot-line clearance | defenders ahead on the way to the goal), 140  1 action
    receive  (incoming-line clearance | marker | goal distance | defenders ahead), own view, 81
             states, chained to the shoot states (81 + 140 states)                              1 action

The four "pass to receiver i" behaviours share the pass module, evaluated on receiver i's features.
The behaviour values V are read from each module's planner (``planner.V[state]``).

Pretrain procedure (``mas pretrain CONFIG`` / ``pretrain_behaviours``): ``algo.pretrain.trials``
episodes of the configured game (env seeds ``pretrain.seed + k``) in which the passer picks one of
its five behaviours uniformly at random. Every other episode (``pretrain.scatter``) starts from a
scattered scene instead of the game's own start (attackers anywhere in x in [-7.5, 7.5], defenders in
x in [-6, 7.5] outside the penalty area, 1 m apart, random headings, the ball at a random attacker's
device), so that situations near the goal, rare under random play, are seen too. Each decision
gives its behaviour's module a transition in that module's own state space, reward 1 for the
behaviour's success, 0 otherwise:

    pass to receiver i -> pass module: s = pass state of receiver i (passer's observation), terminal,
        r = 1 if the step ended with receiver i trapping the ball ("received" and receiver i is
        the next passer), else 0 (intercepted, loose, out, a kick that did not come off ...).
    dribble-shoot -> shoot module: r = 1 (terminal) on a goal; a dribble that goes on (the step
        ended at the decision cap with the same passer) is a non-terminal transition to the next
        shoot state, r = 0, duration = the step's seconds; anything else is terminal with r = 0.
    receive module ("the value of receiving the ball from the receiver's own view"): receiver i's
        *own* observation at the pass decision gives its receive state; a received pass moves it to
        the shoot state of its own observation after the reception (r = 0, the step's duration), a
        failed one ends (r = 0); the shoot transitions above are added to its shoot part too. So
        V_receive = P(reception) x the discounted scoring value of where the receiver gets the ball:
        how close the receiver is to achieving the team's goal once it has the ball.

So V_pass is an estimated reception probability, V_shoot the discounted probability (module gamma
per second) that dribbling on and shooting scores, V_receive their chain. Modules are stored with
``mas.save`` at ``<pretrain.cache>/behaviours-<hash>.mas``, the hash (sha256) taken over the
pretrain section, the game options and the feature bins; a present file is loaded, not retrained.
Each run folder gets a copy, ``modules.mas``.

Other's state value estimation: for each receiver i the passer reconstructs receiver i's view from
its own observation (``mas.estimation.reconstruct_view``; the gate computes it as
``Scene.seen_from(i)``, the same estimate without the rotation, tested equal for these features) and
evaluates its own receive module on it. At each decision the nine module states come from one compiled
call (``mas.estimation_kernel``, tested equal to the Python features; ``Behaviours.reference_values``
is the Python path).

Thresholds (defaults, configurable): V_pass >= 0.7 (reception probability; the median pass is 0.83),
V_shoot >= 0.2 and V_receive >= 0.1 (about the 84th and the 75th percentile over random-play decisions;
shot thresholds 0.15 and 0.3 gave lower greedy gates, 7 % against 8 % over 3 seeds).

Top layer: ``mas.gate.Gate`` (SMDP Q-learning, tau = frames·dt s) over the binarized values
(``mas.gate.Binarizer``; thresholds ``algo.thresholds``): 512 states with the estimators, 32 without;
epsilon-greedy with ``algo.epsilon`` (0.2). Each attacker hosts its own gate copy; it updates its copy
with the decisions it took as passer (the next decision's state s' is the next passer's, which
travels with the episode's report after the episode: nothing is communicated during it); after the
episode the copies are merged by summing their deltas (``mas.circulation``) and every copy becomes the
team table. The modules are fixed during gate learning, so the five players' identical copies of
them are held once in memory.

Logged per trial: outcome, passes, frames, steps, ``actions`` (per behaviour, the trial's count),
epsilon; TensorBoard also ``train/{success,failure,draw}_rate`` over the last 100 trials,
``train/action_freq/<behaviour>`` (share of the last 100 trials' decisions), and every
``algo.image_every`` trials a top view of that episode (``train/episode``: 12 frames spread over
the episode, tiled 4 across, as the paper's Fig. 14). ``tables.mas`` (the team gate) is written at the end.

Distributed (``mas train --workers N`` / ``--address`` / ``--resume``; :data:`GATE`, a
:class:`trainers.distributed.program.Program`): the driver loads (or pretrains) the modules once, copies
them into the run folder as ``modules.mas`` (a resumed run reuses that copy) and ships the snapshot to
every worker once; a worker plays trial k exactly as above (same env seed, same per-trial action stream
``(seed, k, GATE_STREAM)``, learning after each of its episodes) and ships the record and the episode's
decisions (and the trial's image, if it has one); the master applies trial k's decisions with
``learn_episode`` (update the copies, then circulate) strictly in trial order. The result is the
single-process learner fed every trial's decisions in trial order, gathered on tables at most
``max_staleness`` trials old; with ``max_staleness=0`` (and with ``--workers 0``) it is this run exactly,
tables and metrics (but ``wall_s``). The per-trial scalars and images above are logged by the driver
(:class:`GateTrialLog`, whose windows travel in checkpoints); ``tables.mas`` and ``modules.mas`` have the
single-process format, so ``mas eval RUN_DIR`` works on either.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from collections import Counter, deque
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from tqdm import tqdm

import mas
from mas.circulation import circulate_episode
from mas.estimation import FeatureBins, ObsLayout, Scene, pass_features, receive_features, shot_features
from mas import estimation_kernel as kernel
from mas.gate import Binarizer, Gate
from trainers.config import AlgoConfig, ConfigError, ExperimentConfig
from trainers.distributed.program import Local, Program, TrialLog
from trainers.games import make_env
from trainers.registry import RunContext, register_algo
from trainers.tabular import episode_seed

TABLES = "tables.mas"
MODULES = "modules.mas"
ACTIONS = ("pass_1", "pass_2", "pass_3", "pass_4", "dribble_shoot")
SHOOT = 4
FEATURE_VERSION = 4   # 4: the shoot module's finer bins (36 -> 140 states)
# Bin edges of the modules' states (part of the pretrain cache key); () = feature not used.
PASS_EDGES = ((4.0, 8.0), (0.6, 1.5), (1.2, 2.5), (1.0, 2.0))            # 3·3·3·3 = 81 states
# The shoot bins are finer than the others' because the gate's best use of V_shoot is telling a shot worth
# taking from one that is not: with 4·3·3 = 36 states (version 3) V_shoot ranked dribble-shoot outcomes
# with an AUC of 0.69 and the learned greedy gate scored 3-5 % (always dribble-shoot: 13.5 %); with these
# 7·5·4 it is 0.75 and the gate 8 % (6 seeds; issue 4's note). More pretraining did not help either bin set.
SHOT_EDGES = ((3.0, 4.5, 6.0, 7.5, 9.0, 11.0), (0.5, 1.0, 1.5, 2.5), (1.0, 2.0, 3.0))  # 7·5·4 = 140 states
RECV_EDGES = ((), (0.6, 1.5), (1.2, 2.5), (6.0, 10.0), (1.0, 2.0))       # 81 states (+ 140 shoot states)
GATE_STREAM = 0x6A7E
PRETRAIN_STREAM = 0x9E7A


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PretrainConfig(_Strict):
    trials: int = Field(3000, gt=0, description="Random-behaviour episodes the modules are trained on.")
    seed: int = Field(1_000_000, ge=0, description="Env seed of pretrain episode k is seed + k.")
    gamma: float = Field(0.95, ge=0.0, lt=1.0, description="Modules' discount per second.")
    scatter: bool = Field(True, description="Every other pretrain episode starts from a scattered scene.")
    cache: str = Field("runs/cache", description="Folder of the cached module artifacts.")


class Thresholds(_Strict):
    """Binarization: a value >= its threshold is bit 1."""

    pass_value: float = Field(0.7, description="V_pass (estimated reception probability).")
    shot_value: float = Field(0.2, description="V_shoot (discounted scoring probability).")
    receive_value: float = Field(0.1, description="V_receive of a reconstructed receiver view.")


class GateAlgoConfig(AlgoConfig):
    """Two-layer gate over pretrained behaviour modules (paper §4)."""

    name: Literal["gate"] = "gate"
    estimators: bool = Field(True, description="Receivers' state value estimators in the gate state "
                             "(512 states) or not (32).")
    epsilon: float = Field(0.2, ge=0.0, le=1.0, description="Random-action rate while learning.")
    alpha: float = Field(0.1, gt=0.0, le=1.0, description="Gate learning rate (with alpha_schedule "
                         "'visits': its floor).")
    alpha_schedule: Literal[Gate.SCHEDULES] = Field(  # type: ignore[valid-type]
        "constant", description="Step size of the gate's Q update: 'constant' alpha, or 'visits': "
        "max(alpha, 1/n) for an entry's n-th update (a sample average; see mas.gate).")
    gamma: float = Field(0.99, ge=0.0, le=1.0, description="Gate discount per second (semi-Markov).")
    q_init: float = Field(0.0, description="Initial gate Q.")
    thresholds: Thresholds = Field(default_factory=Thresholds)
    pretrain: PretrainConfig = Field(default_factory=PretrainConfig)
    image_every: int = Field(0, ge=0, description="A top-view image of the episode every N trials "
                             "(TensorBoard train/episode); 0: none.")
    window: int = Field(100, gt=0, description="Trials of the train/*_rate scalars.")


# ------------------------------------------------------------------------------ lower layer
class Behaviours:
    """The a-priori modules and the 9 (or 5) gate inputs computed from one attacker's observation."""

    def __init__(self, snapshot: dict, layout: ObsLayout):
        if snapshot.get("version") != FEATURE_VERSION:   # other bins: its V would be read at wrong states
            raise ValueError(f"behaviour modules of feature version {snapshot.get('version')!r}; this code "
                             f"bins version {FEATURE_VERSION}: pretrain them again (mas pretrain CONFIG)")
        self.layout = layout
        self.pass_bins, self.shot_bins, self.recv_bins = (FeatureBins(PASS_EDGES), FeatureBins(SHOT_EDGES),
                                                          FeatureBins(RECV_EDGES))
        self.modules = {k: mas.LearningModule.from_snapshot(snapshot[k]) for k in ("pass", "shoot", "receive")}
        # Fixed during gate learning: read each planner's V once.
        self.V = {k: m.planner.V.tolist() for k, m in self.modules.items()}
        self.stats = snapshot.get("stats", {})
        self._kernel_args = (kernel.pairs(layout), *kernel.packed_edges(self.pass_bins),
                             *kernel.packed_edges(self.shot_bins), *kernel.packed_edges(self.recv_bins))
        self._states = np.zeros(9, dtype=np.int64)

    def states(self, obs, estimators: bool = True) -> list[int]:
        """The modules' states of the 4 passes, the shot and (with ``estimators``) the 4 receivers' views."""
        kernel.behaviour_states(np.ascontiguousarray(obs), *self._kernel_args, estimators, self._states)
        return self._states[:9 if estimators else 5].tolist()

    def values(self, obs, estimators: bool = True) -> list[float]:
        """The 9 (or 5) gate inputs: each behaviour's V at its state (``states``, compiled)."""
        st = self.states(obs, estimators)
        Vp, Vr = self.V["pass"], self.V["receive"]
        out = [Vp[st[0]], Vp[st[1]], Vp[st[2]], Vp[st[3]], self.V["shoot"][st[4]]]
        if estimators:
            out += [Vr[st[5]], Vr[st[6]], Vr[st[7]], Vr[st[8]]]
        return out

    def reference_values(self, obs, estimators: bool = True) -> list[float]:
        """``values`` from the Python feature functions of ``mas.estimation`` (the specification)."""
        L, V = self.layout, self.V
        sc = Scene(obs, L)
        out = [V["pass"][self.pass_bins(pass_features(sc, i, L))] for i in range(4)]
        out.append(V["shoot"][self.shot_bins(shot_features(sc, L))])
        if estimators:  # receiver i's reconstructed view (Scene.seen_from == reconstruct_view for these features)
            for i in range(4):
                out.append(V["receive"][self.recv_bins(receive_features(sc.seen_from(i), L))])
        return out


def pretrain_key(config: ExperimentConfig) -> str:
    doc = {"pretrain": config.algo.pretrain.model_dump(exclude={"cache"}), "game": config.game.model_dump(mode="json"),
           "edges": [PASS_EDGES, SHOT_EDGES, RECV_EDGES], "version": FEATURE_VERSION}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def cache_path(config: ExperimentConfig) -> Path:
    return Path(config.algo.pretrain.cache) / f"behaviours-{pretrain_key(config)}.mas"


def scattered_scene(rng, reach: float) -> dict:
    """A random 5-on-4 situation anywhere on the field (pretraining; see the module docstring)."""
    placed: list[tuple[float, float]] = []

    def sample(x_lo, x_hi, ok):
        while True:
            x, y = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(-5.0, 5.0))
            if ok(x, y) and all((x - a) ** 2 + (y - b) ** 2 >= 1.0 for a, b in placed):
                placed.append((x, y))
                return x, y

    off = [(*sample(-7.5, 7.5, lambda x, y: True), float(rng.uniform(-math.pi, math.pi))) for _ in range(5)]
    dfn = [(*sample(-6.0, 7.5, lambda x, y: not (x > 6.4 and abs(y) < 3.6)), float(rng.uniform(-math.pi, math.pi)))
           for _ in range(4)]
    x, y, th = off[int(rng.integers(5))]
    return {"offense": off, "defense": dfn, "ball": (x + reach * math.cos(th), y + reach * math.sin(th))}


def pretrain_behaviours(config: ExperimentConfig, *, progress: bool = False) -> dict:
    """Train the pass, shoot and receive modules on random-behaviour episodes (see the module docstring)."""
    pc = config.algo.pretrain
    env = make_env(config.game)
    layout = ObsLayout(env.observation_names("offense_0"))
    wp = env.world.params
    dt, reach = wp.frame_dt, wp.robot_radius + wp.ball_radius + 0.01
    pb, sb, rb = FeatureBins(PASS_EDGES), FeatureBins(SHOT_EDGES), FeatureBins(RECV_EDGES)
    R = rb.n_states
    modules = {"pass": mas.LearningModule(pb.n_states, 1, gamma=pc.gamma),
               "shoot": mas.LearningModule(sb.n_states, 1, gamma=pc.gamma),
               "receive": mas.LearningModule(R + sb.n_states, 1, gamma=pc.gamma)}
    counts = Counter()
    rng = np.random.default_rng((pc.seed, PRETRAIN_STREAM))

    def shoot(t):  # a shoot transition into the shoot module and the receive module's shoot part
        s, r, s2, tau, done = t
        modules["shoot"].observe((s, 0, r, s2, tau, done))
        modules["receive"].observe((R + s, 0, r, R + s2, tau, done))

    try:
        for k in tqdm(range(pc.trials), desc="pretrain", unit="trial", disable=not progress):
            options = {"scene": scattered_scene(rng, reach)} if pc.scatter and k % 2 else None
            obs, infos = env.reset(seed=pc.seed + k, options=options)
            while env.agents:
                p = next(a for a in env.agents if infos[a]["passer"])
                a = int(rng.integers(5))
                o = obs[p]
                receivers = infos[p]["receivers"]
                if a < SHOOT:
                    s_pass = pb(pass_features(o, a, layout))
                    s_recv = rb(receive_features(obs[receivers[a]], layout))
                obs, _, _, _, infos = env.step({ag: (a if ag == p else 0) for ag in env.agents})
                info = infos[p]
                tau = info["frames"] * dt
                if a < SHOOT:
                    q = receivers[a]
                    ok = info["event"] == "received" and infos[q]["passer"]
                    modules["pass"].observe((s_pass, 0, 1.0 if ok else 0.0, 0, tau, True))
                    if ok:
                        modules["receive"].observe((s_recv, 0, 0.0, R + sb(shot_features(obs[q], layout)), tau, False))
                    else:
                        modules["receive"].observe((s_recv, 0, 0.0, 0, tau, True))
                    counts["pass"] += 1
                    counts["pass_ok"] += int(ok)
                else:
                    s = sb(shot_features(o, layout))
                    if info["event"] == "time_cap" and infos[p]["passer"]:
                        shoot((s, 0.0, sb(shot_features(obs[p], layout)), tau, False))
                    else:
                        goal = info["event"] == "goal"
                        shoot((s, 1.0 if goal else 0.0, 0, tau, True))
                        counts["shot_end"] += 1
                        counts["goal"] += int(goal)
                    counts["shoot"] += 1
    finally:
        env.close()
    for m in modules.values():
        m.replan(full=True)
    return {"kind": "GateBehaviours", "version": FEATURE_VERSION, "key": pretrain_key(config),
            **{k: m.export() for k, m in modules.items()}, "stats": dict(counts)}


def load_or_pretrain(config: ExperimentConfig, *, progress: bool = False, log=None) -> tuple[dict, Path, bool]:
    """The cached modules for ``config`` (pretrained and saved first if absent): (snapshot, path, trained)."""
    path = cache_path(config)
    if path.is_file():
        try:
            return mas.load(path), path, False
        except mas.CorruptSnapshotError as err:
            if log:
                log(f"gate: ignoring unusable module cache ({err}); pretraining again")
    snap = pretrain_behaviours(config, progress=progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    mas.save(snap, path)
    return snap, path, True


# ------------------------------------------------------------------------------ top layer
class GateTeam:
    """Five attackers, each with its gate copy; the lower layer is shared (fixed)."""

    def __init__(self, algo: GateAlgoConfig, behaviours: Behaviours, agents: list[str]):
        t = algo.thresholds
        n_recv = 4 if algo.estimators else 0
        self.algo = algo
        self.behaviours = behaviours
        self.binarizer = Binarizer([t.pass_value] * 4 + [t.shot_value] + [t.receive_value] * n_recv)
        self.agents = list(agents)
        self.gates = {a: Gate(self.binarizer.n_states, len(ACTIONS), alpha=algo.alpha, gamma=algo.gamma,
                              q_init=algo.q_init, schedule=algo.alpha_schedule) for a in self.agents}
        self.team = self.gates[self.agents[0]].export()

    def state(self, obs) -> int:
        return self.binarizer(self.behaviours.values(obs, self.algo.estimators))

    def learn_episode(self, decisions: list[tuple]) -> None:
        """``decisions``: (agent, s, a, r, tau, done) in order; s' of one is the next one's s. Each
        decider's copy learns its own decisions, then the team circulates (``circulate_episode``: the
        same tables as ``Gate.update`` per decision and ``circulate``, on the touched entries only)."""
        self.team = circulate_episode(self.gates, self.team, decisions)

    def load(self, snapshot: dict) -> None:
        for g in self.gates.values():
            g.load(snapshot)
        self.team = self.gates[self.agents[0]].export()


def play(env, team: GateTeam, seed: int, rng, epsilon: float, learn: bool, frames_out: list | None = None,
         timing: dict | None = None, decisions_out: list | None = None, trial: int | None = None) -> dict:
    """One episode; returns its record (without ``trial``). ``decisions_out`` (if given) is extended with
    the episode's decisions ``(agent, s, a, r, tau, done)``, what ``GateTeam.learn_episode`` takes.
    ``trial`` sets the env's trial counter (its ``infos`` and the image caption; the play is the same)."""
    clock = time.perf_counter
    dt = env.world.params.frame_dt
    t0 = clock()
    obs, infos = env.reset(seed=seed, options=None if trial is None else {"trial": trial})
    env_s = clock() - t0
    learn_s = 0.0
    if frames_out is not None:  # a top view every 10 physics frames (World.on_frame; the world is new after reset)
        frames_out.append(env.render())
        tick = [0]

        def hook():
            tick[0] += 1
            if tick[0] % 10 == 0:
                frames_out.append(env.render())

        env.world.on_frame = hook
    decisions, counts, frames = [], [0] * len(ACTIONS), 0
    info = {}
    while env.agents:
        t0 = clock()
        p = next(a for a in env.agents if infos[a]["passer"])
        s = team.state(obs[p])
        a = team.gates[p].act(s, epsilon, rng)
        t1 = clock()
        obs, rewards, _, _, infos = env.step({ag: (a if ag == p else 0) for ag in env.agents})
        t2 = clock()
        learn_s += t1 - t0
        env_s += t2 - t1
        info = infos[p]
        counts[a] += 1
        frames += info["frames"]
        decisions.append((p, s, a, float(rewards[p]), info["frames"] * dt, "outcome" in info))
    if frames_out is not None:
        frames_out.append(env.render())
        env.world.on_frame = None
    if decisions_out is not None:
        decisions_out.extend(decisions)
    if learn:
        t0 = clock()
        team.learn_episode(decisions)
        learn_s += clock() - t0
    if timing is not None:
        timing["env_s"] = timing.get("env_s", 0.0) + env_s
        timing["learner_s"] = timing.get("learner_s", 0.0) + learn_s
    return {"outcome": info["outcome"], "passes": int(info["passes"]), "frames": frames, "steps": len(decisions),
            "actions": dict(zip(ACTIONS, counts))}


def episode_image(frames: list, max_frames: int = 12, columns: int = 4, scale: int = 2) -> np.ndarray:
    """Up to ``max_frames`` frames spread over the episode, down-scaled and tiled (H×W×3 uint8)."""
    if len(frames) > max_frames:
        idx = np.linspace(0, len(frames) - 1, max_frames).round().astype(int)
        frames = [frames[i] for i in idx]
    tiles = [np.asarray(f)[::scale, ::scale] for f in frames]
    h, w = tiles[0].shape[:2]
    rows = math.ceil(len(tiles) / columns)
    grid = np.full((rows * h, columns * w, 3), 255, dtype=np.uint8)
    for k, t in enumerate(tiles):
        r, c = divmod(k, columns)
        grid[r * h:(r + 1) * h, c * w:(c + 1) * w] = t[..., :3]
    return grid



def make_team(algo: GateAlgoConfig, env, snapshot: dict) -> GateTeam:
    """The five attackers of ``env`` with gates of ``algo`` over the behaviour modules ``snapshot``."""
    agents = [a for a in env.possible_agents if a.startswith("offense_")]
    return GateTeam(algo, Behaviours(snapshot, ObsLayout(env.observation_names(agents[0]))), agents)


def build(config: ExperimentConfig, log=None, render: bool = False):
    snap, path, trained = load_or_pretrain(config, log=log)
    env = make_env(config.game, **({"render_mode": "rgb_array"} if render else {}))
    return env, make_team(config.algo, env, snap), snap, path, trained


def wants_images(config: ExperimentConfig) -> bool:
    """Whether trials are rendered for ``train/episode`` (every ``image_every`` trials, TensorBoard on)."""
    return config.algo.image_every > 0 and config.logging.tensorboard


class GatePlayer(Local):
    """One team playing trials as the single-process run does: trial k from env seed
    ``episode_seed(seed, k)``, action noise from ``default_rng((seed, k, GATE_STREAM))`` (its own stream,
    so who plays it does not matter), learning (``learn_episode``) after each episode.

    ``play`` returns ``(k, record, {"decisions": [...], "image": HxWx3 uint8 | None})``; an image every
    ``image_every`` trials when ``images`` (its env renders ``rgb_array``)."""

    def __init__(self, config: ExperimentConfig, env, snapshot: dict, images: bool = False):
        self.config = config
        self.team = make_team(config.algo, env, snapshot)
        self.images = images

    def play(self, env, trial: int) -> tuple:
        algo = self.config.algo
        start = time.perf_counter()
        rng = np.random.default_rng((self.config.seed, trial, GATE_STREAM))
        shots = [] if self.images and trial % algo.image_every == 0 else None
        decisions: list[tuple] = []
        rec = play(env, self.team, episode_seed(self.config.seed, trial), rng, algo.epsilon, learn=True,
                   frames_out=shots, decisions_out=decisions, trial=trial)
        rec = {"trial": trial, **rec, "epsilon": algo.epsilon, "wall_s": time.perf_counter() - start}
        return trial, rec, {"decisions": decisions, "image": episode_image(shots) if shots else None}

    def export(self) -> dict:
        return self.team.team

    def load(self, tables: dict) -> None:
        self.team.load(tables)


class GateTrialLog(TrialLog):
    """``train/{success,failure,draw}_rate`` and ``train/action_freq/<behaviour>`` over the last
    ``algo.window`` trials, and the ``train/episode`` image of a trial that has one."""

    def __init__(self, algo: GateAlgoConfig):
        self.recent: deque[str] = deque(maxlen=algo.window)
        self.recent_actions: deque[list[int]] = deque(maxlen=algo.window)
        # window sums kept as trials come and go (exact: ints): the driver logs every trial serially
        self._totals = [0] * len(ACTIONS)
        self._outcomes = dict.fromkeys(("success", "failure", "draw"), 0)

    def _push(self, outcome: str, actions: list[int]) -> None:
        if len(self.recent_actions) == self.recent_actions.maxlen:
            self._totals = [t - c for t, c in zip(self._totals, self.recent_actions[0])]
            self._outcomes[self.recent[0]] -= 1
        self.recent.append(outcome)
        self.recent_actions.append(actions)
        self._totals = [t + c for t, c in zip(self._totals, actions)]
        self._outcomes[outcome] += 1

    def log(self, logger, trial: int, record: dict, experience) -> None:
        self._push(record["outcome"], [record["actions"][n] for n in ACTIONS])
        if experience is not None and experience.get("image") is not None:
            logger.image("train/episode", experience["image"], trial)
        if not logger.scalars_due:   # TensorBoard off, or not a log_every trial
            return
        for o in ("success", "failure", "draw"):
            logger.scalar(f"train/{o}_rate", self.rate(o), trial)
        total = max(1, sum(self._totals))
        for n, c in zip(ACTIONS, self._totals):
            logger.scalar(f"train/action_freq/{n}", c / total, trial)

    def rate(self, outcome: str) -> float:
        return self._outcomes[outcome] / max(1, len(self.recent))

    def state(self) -> dict:
        return {"recent": list(self.recent), "actions": [list(a) for a in self.recent_actions]}

    def restore(self, state) -> None:
        if state:
            for outcome, actions in zip(state["recent"], state["actions"]):
                self._push(outcome, list(actions))


class GateProgram(Program):
    """``algo: gate`` on the distributed runner (see the module docstring, "Distributed")."""

    def setup(self, config: ExperimentConfig, run_dir) -> dict:
        """The behaviour modules: the run folder's ``modules.mas`` when resuming, else the cache's
        (pretrained first if absent), copied into the run folder."""
        log = lambda m: print(m, file=sys.stderr)  # noqa: E731
        own = Path(run_dir) / MODULES
        if own.is_file():
            try:
                snap = mas.load(own)
            except mas.CorruptSnapshotError as err:
                raise ConfigError(f"{own}: {err}") from None
            if snap.get("key") != pretrain_key(config):
                raise ConfigError(f"{own}: modules of another pretrain config or feature version "
                                  f"(key {snap.get('key')}, this config's is {pretrain_key(config)})")
            log(f"gate: modules loaded from {own}")
            return snap
        snap, path, trained = load_or_pretrain(config, log=log)
        log(f"gate: modules {'pretrained into' if trained else 'loaded from'} {path}")
        mas.save(snap, own)
        return snap

    def make_env(self, config: ExperimentConfig, *, playing: bool):
        return make_env(config.game, **({"render_mode": "rgb_array"} if playing and wants_images(config) else {}))

    def master(self, config: ExperimentConfig, env, shared: dict) -> GatePlayer:
        return GatePlayer(config, env, shared)  # its team's table is the master's; it never plays

    def apply(self, master: GatePlayer, experience: dict) -> None:
        master.team.learn_episode(experience["decisions"])

    def player(self, config: ExperimentConfig, env, shared: dict) -> GatePlayer:
        return GatePlayer(config, env, shared, images=wants_images(config))

    def trial_log(self, config: ExperimentConfig) -> GateTrialLog:
        return GateTrialLog(config.algo)

    def save(self, run_dir, config: ExperimentConfig, tables: dict, shared: dict) -> None:
        mas.save({"kind": "GateRun", "gate": tables, "modules_key": shared.get("key")}, Path(run_dir) / TABLES)


GATE = GateProgram()


def run(config: ExperimentConfig, ctx: RunContext) -> None:
    """The single-process run (what ``mas reproduce`` calls; ``mas train --workers 0`` is it, checkpointed)."""
    snap = GATE.setup(config, ctx.run_dir)
    env = GATE.make_env(config, playing=True)
    player, trial_log = GATE.player(config, env, snap), GATE.trial_log(config)
    try:
        with tqdm(total=config.trials, desc="5-on-4 gate", unit="trial", disable=None) as bar:
            for k in range(config.trials):
                trial, rec, experience = player.play(env, k)
                ctx.logger.write(rec)
                trial_log.log(ctx.logger, trial, rec, experience)
                bar.update()
                bar.set_postfix(success=f"{trial_log.rate('success'):.0%}")
    finally:
        env.close()
    GATE.save(ctx.run_dir, config, player.export(), snap)


def evaluate(config: ExperimentConfig, run_dir, *, trials: int, epsilon: float, restrict: dict, seed: int) -> dict:
    """``mas eval``: the run's team gate and modules, no learning, ``epsilon``-greedy."""
    from trainers.evaluate import check_restrict, eval_episode_seed

    check_restrict(restrict, {})
    run_dir = Path(run_dir)
    tables = mas.load(run_dir / TABLES)
    snap = mas.load(run_dir / MODULES)
    env = make_env(config.game)
    try:
        try:
            team = make_team(config.algo, env, snap)
        except ValueError as err:   # modules of an older feature version
            raise ConfigError(f"{run_dir / MODULES}: {err}") from None
        team.load(tables["gate"])
        out = []
        for k in range(trials):
            rng = np.random.default_rng((seed, k, GATE_STREAM, 1))
            rec = play(env, team, eval_episode_seed(seed, k), rng, epsilon, learn=False)
            out.append({"trial": k, **rec})
    finally:
        env.close()
    return {"trials": out}


register_algo("gate", GateAlgoConfig, run, evaluate=evaluate, distributed=GATE)
