"""The lower layer of the 5-on-4 gate: the a-priori behaviour modules, their features and pretraining.

Three ``mas.LearningModule`` s, each over its own small egocentric state binned from the features of
``mas.estimation`` (the observation of one attacker):

    pass     (distance to the receiver | pass-line clearance | the receiver's marker distance |
             pressure: nearest defender to me), 81 states                                       1 action
    shoot    (goal distance | shot-line clearance | defenders ahead on the way to the goal), 140  1 action
    receive  (incoming-line clearance | marker | goal distance | defenders ahead), own view, 81
             states, chained to the shoot states (81 + 140 states)                              1 action

The four "pass to receiver i" behaviours share the pass module, evaluated on receiver i's features.
The behaviour values V are read from each module's planner (``planner.V[state]``). The shoot bins are
finer than the others' because the gate's best use of V_shoot is telling a shot worth taking from one
that is not.

Pretraining (``mas pretrain CONFIG`` / :func:`pretrain_behaviours`): ``algo.pretrain.trials`` episodes of
the configured game (env seeds ``pretrain.seed + k``) in which the passer picks one of its five
behaviours uniformly at random. Every other episode (``pretrain.scatter``) starts from a scattered scene
instead of the game's own start (attackers anywhere in x in [-7.5, 7.5], defenders in x in [-6, 7.5]
outside the penalty area, 1 m apart, random headings, the ball at a random attacker's device), so that
situations near the goal, rare under random play, are seen too. Each decision gives its behaviour's
module a transition in that module's own state space, reward 1 for the behaviour's success, else 0:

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

So V_pass is an estimated reception probability, V_shoot the discounted probability (module gamma per
second) that dribbling on and shooting scores, V_receive their chain. Modules are stored with
``mas.save`` at ``<pretrain.cache>/behaviours-<hash>.mas``, the hash (sha256) taken over the pretrain
section, the game and the feature bins; a present file is loaded, not retrained.

Other's state value estimation: for each receiver i the passer reconstructs receiver i's view from its
own observation (``mas.estimation.reconstruct_view``; computed as ``Scene.seen_from(i)``, the same
estimate without the rotation, tested equal for these features) and evaluates its own receive module on
it. At each decision the nine module states come from one compiled call (``mas.estimation_kernel``,
tested equal to the Python features of ``mas.estimation``).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
from tqdm import tqdm

import mas
from mas import estimation_kernel as kernel
from mas.estimation import FeatureBins, ObsLayout, pass_features, receive_features, shot_features
from trainers.games import make_env
from trainers.schema import ExperimentConfig

ACTIONS = ("pass_1", "pass_2", "pass_3", "pass_4", "dribble_shoot")
SHOOT = 4
FEATURE_VERSION = 4   # bump when the bins change: a module's V would be read at the wrong states
# Bin edges of the modules' states (part of the pretrain cache key); () = feature not used.
PASS_EDGES = ((4.0, 8.0), (0.6, 1.5), (1.2, 2.5), (1.0, 2.0))            # 3·3·3·3 = 81 states
SHOT_EDGES = ((3.0, 4.5, 6.0, 7.5, 9.0, 11.0), (0.5, 1.0, 1.5, 2.5), (1.0, 2.0, 3.0))  # 7·5·4 = 140 states
RECV_EDGES = ((), (0.6, 1.5), (1.2, 2.5), (6.0, 10.0), (1.0, 2.0))       # 81 states (+ 140 shoot states)
PRETRAIN_STREAM = 0x9E7A


class Behaviours:
    """The a-priori modules and the 9 (or 5) gate inputs computed from one attacker's observation."""

    def __init__(self, snapshot: dict, layout: ObsLayout):
        if snapshot.get("version") != FEATURE_VERSION:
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


