"""The two-layer system of the paper's §4 on the 5-on-4 game: behaviour modules, receivers' state value
estimation, a Q-learning gate on top, tables circulated among the five attackers after each episode.

Lower layer (given a priori, ``pretrain``): three ``mas.LearningModule`` s, each over its own small
egocentric state binned from the features of ``mas.estimation`` (the observation of one attacker):

    pass     (distance to the receiver | pass-line clearance | the receiver's marker distance |
             pressure: nearest defender to me), 81 states                                       1 action
    shoot    (goal distance | shot-line clearance | defenders ahead on the way to the goal), 36   1 action
    receive  (incoming-line clearance | marker | goal distance | defenders ahead), own view, 81
             states, chained to the shoot states (81 + 36 states)                               1 action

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
evaluates its own receive module on it.

Thresholds (defaults, configurable): V_pass >= 0.7 (reception probability; the median pass is 0.83),
V_shoot >= 0.2 and V_receive >= 0.1 (about the 75th percentile of each over random-play decisions).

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
from mas.circulation import circulate
from mas.estimation import FeatureBins, ObsLayout, Scene, pass_features, receive_features, shot_features
from mas.gate import Binarizer, Gate
from trainers.config import AlgoConfig, ExperimentConfig
from trainers.games import make_env
from trainers.registry import RunContext, register_algo
from trainers.tabular import episode_seed

TABLES = "tables.mas"
MODULES = "modules.mas"
ACTIONS = ("pass_1", "pass_2", "pass_3", "pass_4", "dribble_shoot")
SHOOT = 4
FEATURE_VERSION = 3
# Bin edges of the modules' states (part of the pretrain cache key); () = feature not used.
PASS_EDGES = ((4.0, 8.0), (0.6, 1.5), (1.2, 2.5), (1.0, 2.0))            # 3·3·3·3 = 81 states
SHOT_EDGES = ((4.0, 7.0, 10.0), (0.8, 2.0), (1.0, 2.0))                  # 4·3·3 = 36 states
RECV_EDGES = ((), (0.6, 1.5), (1.2, 2.5), (6.0, 10.0), (1.0, 2.0))       # 81 states (+ 36 shoot states)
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
    alpha: float = Field(0.1, gt=0.0, le=1.0, description="Gate learning rate.")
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
        self.layout = layout
        self.pass_bins, self.shot_bins, self.recv_bins = (FeatureBins(PASS_EDGES), FeatureBins(SHOT_EDGES),
                                                          FeatureBins(RECV_EDGES))
        self.modules = {k: mas.LearningModule.from_snapshot(snapshot[k]) for k in ("pass", "shoot", "receive")}
        # Fixed during gate learning: read each planner's V once.
        self.V = {k: m.planner.V.tolist() for k, m in self.modules.items()}
        self.stats = snapshot.get("stats", {})

    def values(self, obs, estimators: bool = True) -> list[float]:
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
                              q_init=algo.q_init) for a in self.agents}
        self.team = self.gates[self.agents[0]].export()

    def state(self, obs) -> int:
        return self.binarizer(self.behaviours.values(obs, self.algo.estimators))

    def learn_episode(self, decisions: list[tuple]) -> None:
        """``decisions``: (agent, s, a, r, tau, done) in order; s' of one is the next one's s."""
        for k, (agent, s, a, r, tau, done) in enumerate(decisions):
            s2 = decisions[k + 1][1] if k + 1 < len(decisions) else None
            self.gates[agent].update(s, a, r, tau, s2, done or s2 is None)
        self.team = circulate(list(self.gates.values()), self.team)

    def load(self, snapshot: dict) -> None:
        for g in self.gates.values():
            g.load(snapshot)
        self.team = self.gates[self.agents[0]].export()


def play(env, team: GateTeam, seed: int, rng, epsilon: float, learn: bool, frames_out: list | None = None,
         timing: dict | None = None) -> dict:
    """One episode; returns its record (without ``trial``)."""
    clock = time.perf_counter
    dt = env.world.params.frame_dt
    t0 = clock()
    obs, infos = env.reset(seed=seed)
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



def build(config: ExperimentConfig, log=None, render: bool = False):
    snap, path, trained = load_or_pretrain(config, log=log)
    env = make_env(config.game, **({"render_mode": "rgb_array"} if render else {}))
    agents = [a for a in env.possible_agents if a.startswith("offense_")]
    behaviours = Behaviours(snap, ObsLayout(env.observation_names(agents[0])))
    return env, GateTeam(config.algo, behaviours, agents), snap, path, trained


def run(config: ExperimentConfig, ctx: RunContext) -> None:
    algo = config.algo
    log = lambda m: print(m, file=sys.stderr)  # noqa: E731
    images = algo.image_every > 0 and (hasattr(ctx.logger, "image") or getattr(ctx.logger, "_writer", None) is not None)
    env, team, snap, path, trained = build(config, log=log, render=images)
    log(f"gate: modules {'pretrained into' if trained else 'loaded from'} {path}")
    mas.save(snap, ctx.run_dir / MODULES)
    recent: deque[str] = deque(maxlen=algo.window)
    recent_actions: deque[list[int]] = deque(maxlen=algo.window)
    try:
        with tqdm(total=config.trials, desc="5-on-4 gate", unit="trial", disable=None) as bar:
            for k in range(config.trials):
                start = time.perf_counter()
                rng = np.random.default_rng((config.seed, k, GATE_STREAM))
                shots = [] if images and k % algo.image_every == 0 else None
                rec = play(env, team, episode_seed(config.seed, k), rng, algo.epsilon, learn=True, frames_out=shots)
                rec = {"trial": k, **rec, "epsilon": algo.epsilon, "wall_s": time.perf_counter() - start}
                ctx.logger.write(rec)
                recent.append(rec["outcome"])
                recent_actions.append([rec["actions"][n] for n in ACTIONS])
                for o in ("success", "failure", "draw"):
                    ctx.logger.scalar(f"train/{o}_rate", recent.count(o) / len(recent), k)
                tot = np.sum(recent_actions, axis=0)
                for n, c in zip(ACTIONS, tot):
                    ctx.logger.scalar(f"train/action_freq/{n}", c / max(1, tot.sum()), k)
                if shots:
                    ctx.logger.image("train/episode", episode_image(shots), k)
                bar.update()
                bar.set_postfix(success=f"{recent.count('success') / len(recent):.0%}")
    finally:
        env.close()
    mas.save({"kind": "GateRun", "gate": team.team, "modules_key": snap.get("key")}, ctx.run_dir / TABLES)


def evaluate(config: ExperimentConfig, run_dir, *, trials: int, epsilon: float, restrict: dict, seed: int) -> dict:
    """``mas eval``: the run's team gate and modules, no learning, ``epsilon``-greedy."""
    from trainers.evaluate import check_restrict, eval_episode_seed

    check_restrict(restrict, {})
    run_dir = Path(run_dir)
    tables = mas.load(run_dir / TABLES)
    snap = mas.load(run_dir / MODULES)
    env = make_env(config.game)
    try:
        agents = [a for a in env.possible_agents if a.startswith("offense_")]
        team = GateTeam(config.algo, Behaviours(snap, ObsLayout(env.observation_names(agents[0]))), agents)
        team.load(tables["gate"])
        out = []
        for k in range(trials):
            rng = np.random.default_rng((seed, k, GATE_STREAM, 1))
            rec = play(env, team, eval_episode_seed(seed, k), rng, epsilon, learn=False)
            out.append({"trial": k, **rec})
    finally:
        env.close()
    return {"trials": out}


register_algo("gate", GateAlgoConfig, run, evaluate=evaluate)
