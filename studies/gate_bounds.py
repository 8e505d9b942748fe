"""5-on-4: what success any gate over the five behaviours can reach, and oracles that know more.

Plays hand-written gate policies that see only what the learned gate sees (the 9 behaviour values V,
raw or binarized with the configured thresholds), on the evaluation seeds of ``mas eval``
(``eval_episode_seed(config.seed, k)``), through ``trainers.algorithms.gate.team.play`` itself (a
duck-typed team whose "gate" is the policy), and reports success / failure / draw and passes per
episode. Also:

* ``--policy oracle1[:CONT]``: one-step-lookahead oracle. At each decision of an episode, each of the
  five behaviours is tried from the identical simulator state, followed by the fixed continuation
  policy CONT (default ``shoot``); if one of them scores, the episode counts as a success. The
  identical state is obtained by *replay*: reset with the same seed and replay the same action
  prefix (the env is bit-for-bit reproducible per seed and action sequence; ``--check-replay``
  verifies it). This oracle also knows the future shot-noise draws, so it is an upper bound on
  one-step-lookahead gates that follow CONT afterwards.
* ``--policy oracle2[:CONT]``: the same over all 25 two-decision sequences at each decision.
* ``--policy fairN[:CONT]``: the same without knowing the shot noise: per episode, the best of all
  5**N first-N-decision sequences (then CONT) by its success rate over ``--noise-samples`` shot-noise
  draws (the env's generator reseeded after the reset; see ``rollout``); averaged over episodes.
* ``--policy jitterN[:CONT]``: the fairN bound when the start scene is known only to ``--sigma``
  (every robot and the ball moved by N(0, sigma^2) m per axis, headings by N(0, sigma^2) rad; replayed
  through the env's ``scene`` reset option with the seeded reset's shot-noise stream): tells whether
  the oracle's successes are structure a gate could see, or chaos.
* ``--collect NPZ`` / ``--analyze NPZ``: every two-decision sequence (then dribble-shoot) of each
  episode, and the best gate *tables over the binarized 9 values* on them (fit and held-out), and over
  the first 5 alone (the gate without the receivers' values, 32 states: what the estimators can add),
  plus held-out kNN on the raw 9 values and on the modules' 39 continuous input features, and gates
  *learned* (gradient-boosted trees, fitted Q over two decisions) over the raw values, the features,
  the passer's whole observation, and that with the simulator's whole state (every body's heading and
  velocity): what a gate that sees more than the 9 bits could reach without knowing an episode's
  future. The replays, oracles and trees are ``_gate_replay.py``; the analysis of saved trees is
  ``_gate_tables.py``.
* ``--mismatch``: the gate's reconstructed V_receive vs the receive module on the receiver's own view.
* ``--diagnostics``: per-decision discrimination of the values (pass reception by the intended
  receiver vs the V_pass bit; dribble-shoot scoring vs the V_shoot bit), from random play and from
  always-dribble-shoot play.

The behaviour modules come from the pretrain cache under the checkout (``runs/cache``; pretrained there
first if missing, which takes minutes). ``--analyze`` needs scikit-learn (the ``bench`` extra). Run
(or ``python -m studies.gate_bounds ...``):
    mas study gate_bounds --trials 500 --policy all
    mas study gate_bounds --trials 500 --policy oracle1
    mas study gate_bounds --trials 2000 --collect /tmp/tree.npz --analyze /tmp/tree.npz
    mas study gate_bounds --trials 500 --diagnostics
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from trainers.algorithms.gate.behaviours import SHOOT, load_or_pretrain
from trainers.algorithms.gate.plugin import GATE_STREAM
from trainers.algorithms.gate.tabular import TabularGate
from trainers.algorithms.gate.team import GateTeam, make_team, play
from trainers.config import load_config
from trainers.games import make_env
from trainers.seeding import episode_seed, eval_episode_seed
from studies._gate_replay import (check_replay, collect_tree, fair_oracle, jitter_oracle, oracle, p_shoot,
                                  start_features)
from studies._gate_tables import auc, knn_bounds, learned_bounds, table_bounds

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------------ policies
# A policy is f(v) -> action, v = the 9 raw values [Vp1..Vp4, Vs, Vr1..Vr4]; bits are derived with the
# configured thresholds (TH, set in main).
TH = {"pass": 0.7, "shot": 0.2, "recv": 0.1}


def bits(v):
    return ([int(x >= TH["pass"]) for x in v[:4]], int(v[4] >= TH["shot"]), [int(x >= TH["recv"]) for x in v[5:9]])


def p_best_pass(v):
    return int(np.argmax(v[:4]))


def p_best_recv(v):
    return int(np.argmax(v[5:9]))


def make_c(t):  # shoot if V_shoot >= t else pass to argmax V_pass * V_receive
    def f(v):
        if v[4] >= t:
            return SHOOT
        return int(np.argmax([v[i] * v[5 + i] for i in range(4)]))
    return f


def make_value_cmp(k):  # argmax over [k·V_receive_i (pass i), V_shoot]: compare the chained values
    def f(v):
        cand = [k * v[5 + i] for i in range(4)] + [v[4]]
        return int(np.argmax(cand))
    return f


def make_value_cmp2(k):  # argmax over [k·V_pass_i·V_receive_i, V_shoot]
    def f(v):
        cand = [k * v[i] * v[5 + i] for i in range(4)] + [v[4]]
        return int(np.argmax(cand))
    return f


def bits_shoot_first(fallback):
    """Binarized: shoot if the shot bit; else the first receiver with pass & receive bits, else the first
    receiver with the ``fallback`` bit ("pass" or "recv"); else shoot."""
    def f(v):
        bp, bs, br = bits(v)
        if bs:
            return SHOOT
        for i in range(4):
            if bp[i] and br[i]:
                return i
        for i, b in enumerate(bp if fallback == "pass" else br):
            if b:
                return i
        return SHOOT
    return f


def p_bits_pass_first(v):
    """Binarized: pass to the first receiver with pass & receive bits; else shoot."""
    bp, bs, br = bits(v)
    for i in range(4):
        if bp[i] and br[i]:
            return i
    return SHOOT


def policies() -> dict:
    P = {"a_shoot": p_shoot, "b_best_pass": p_best_pass, "b2_best_recv": p_best_recv}
    for t in (0.1, 0.15, 0.2, 0.3, 0.4):
        P[f"c_t{t}"] = make_c(t)
    P["d_bits_shoot_first"] = bits_shoot_first("pass")
    P["d_bits_pass_first"] = p_bits_pass_first
    P["d_bits_recv_shoot"] = bits_shoot_first("recv")
    for k in (0.5, 0.75, 1.0, 1.5, 2.0, 4.0):
        P[f"e_argmax_k{k}Vr_vs_Vs"] = make_value_cmp(k)
        P[f"e_argmax_k{k}VpVr_vs_Vs"] = make_value_cmp2(k)
    return P


# ------------------------------------------------------------------------------ playing
class PolicyLearner:
    """A gate learner that learns nothing: ``policy(values)`` of the 9 raw values (uniform random for
    ``None``, from ``rng``)."""

    def __init__(self, policy, rng=None):
        self.policy, self.rng = policy, rng

    def act(self, agent, features, epsilon=0.0, rng=None):
        if self.policy is None:
            return int(self.rng.integers(5))
        return int(self.policy(list(features.values)))

    def learn_episode(self, decisions):
        pass


def policy_team(team: GateTeam, policy) -> GateTeam:
    """``team``'s attackers and modules with ``policy`` as their gate (always the 9 values)."""
    return GateTeam(team.algo.model_copy(update={"estimators": True}), team.behaviours, team.agents,
                    lambda algo, spec: PolicyLearner(policy))


def eval_policy(env, team, policy, trials, seed, seeds="eval"):
    """Success/failure/draw and passes of ``policy`` through ``gate.play`` on the eval seeds."""
    out = Counter()
    passes = steps = 0
    acts = Counter()
    gated = policy_team(team, policy)
    for k in range(trials):
        rng = np.random.default_rng((seed, k, GATE_STREAM, 1))
        gated.learner.rng = rng
        es = eval_episode_seed(seed, k) if seeds == "eval" else episode_seed(seed, k)
        rec = play(env, gated, es, rng, 0.0, learn=False)
        out[rec["outcome"]] += 1
        passes += rec["passes"]
        steps += rec["steps"]
        acts.update({a: c for a, c in rec["actions"].items()})
    n = trials
    return {"success": out["success"] / n, "failure": out["failure"] / n, "draw": out["draw"] / n,
            "passes/ep": passes / n, "decisions/ep": steps / n,
            "shoot_share": acts["dribble_shoot"] / max(1, sum(acts.values()))}


def view_mismatch(env, team, trials, seed):
    """The gate's V_receive (receive module on the passer's reconstruction of receiver i's view,
    ``Scene.seen_from``) against the same module on receiver i's *own* observation (what the module was
    pretrained on), at every decision of random play; and the goal-distance feature of both."""
    from mas.estimation import Scene, receive_features
    B, L = team.behaviours, team.behaviours.layout
    rng = np.random.default_rng((seed, 98))
    rows = []
    for k in range(trials):
        obs, infos = env.reset(seed=eval_episode_seed(seed, k))
        while env.agents:
            p = next(a for a in env.agents if infos[a]["passer"])
            v = B.values(obs[p], True)
            sc = Scene(obs[p], L)
            for i, q in enumerate(infos[p]["receivers"]):
                est = receive_features(sc.seen_from(i), L)
                own = receive_features(obs[q], L)
                v_own = B.V["receive"][B.recv_bins(own)]
                rows.append((v[5 + i], v_own, est[3], own[3], B.recv_bins(est) == B.recv_bins(own),
                             float(obs[p][L.goal[1]])))
            a = int(rng.integers(5))
            obs, _, _, _, infos = env.step({ag: (a if ag == p else 0) for ag in env.agents})
    R = np.array(rows, dtype=float)
    t = TH["recv"]
    far = R[:, 5] >= 11.99
    return {"receiver views": len(R), "same receive state (est vs own)": R[:, 4].mean(),
            "same V_receive bit": ((R[:, 0] >= t) == (R[:, 1] >= t)).mean(),
            "bit 1 est / bit 1 own": ((R[:, 0] >= t).mean(), (R[:, 1] >= t).mean()),
            "passer's goal distance clipped at 12 m (share of views)": far.mean(),
            "mean goal-distance error est-own (passer clipped)": (R[far, 2] - R[far, 3]).mean() if far.any() else float("nan"),
            "mean goal-distance error est-own (not clipped)": (R[~far, 2] - R[~far, 3]).mean() if (~far).any() else float("nan"),
            "same receive state | passer clipped": R[far, 4].mean() if far.any() else float("nan"),
            "same receive state | not clipped": R[~far, 4].mean() if (~far).any() else float("nan")}


def diagnostics(env, team, trials, seed, mode):
    """Per decision: pass received by the intended receiver; dribble-shoot step outcome."""
    rng = np.random.default_rng((seed, 99))
    passes, shots = [], []   # (V_pass, bit, ok, V_recv, chained_goal) / (V_shoot, bit, step_goal, ends, episode_goal)
    for k in range(trials):
        es = eval_episode_seed(seed, k)
        obs, infos = env.reset(seed=es)
        ep_pass, ep_shot = [], []
        while env.agents:
            p = next(a for a in env.agents if infos[a]["passer"])
            v = team.behaviours.values(obs[p], True)
            a = int(rng.integers(5)) if mode == "random" else SHOOT
            recv = infos[p]["receivers"]
            obs, _, _, _, infos = env.step({ag: (a if ag == p else 0) for ag in env.agents})
            info = infos[p]
            if a < SHOOT:
                q = recv[a]
                ok = info["event"] == "received" and infos[q]["passer"]
                ep_pass.append([v[a], int(v[a] >= TH["pass"]), int(ok), v[5 + a], int(v[5 + a] >= TH["recv"])])
            else:
                ep_shot.append([v[4], int(v[4] >= TH["shot"]), int(info["event"] == "goal"),
                                int(not (info["event"] == "time_cap" and infos[p]["passer"]))])
        goal = int(info.get("outcome") == "success")
        passes += [r + [goal] for r in ep_pass]
        shots += [r + [goal] for r in ep_shot]
    res = {"mode": mode}
    if passes:
        P = np.array(passes)
        res["passes"] = len(P)
        res["pass_ok_rate"] = P[:, 2].mean()
        for b in (1, 0):
            m = P[:, 1] == b
            res[f"pass_ok | Vpass bit={b}"] = (P[m, 2].mean() if m.any() else float("nan"), int(m.sum()))
        res["mean V_pass (predicted)"] = P[:, 0].mean()
        res["AUC V_pass -> received"] = auc(P[:, 0], P[:, 2])
        for b in (1, 0):
            m = P[:, 4] == b
            res[f"episode success after pass | Vrecv bit={b}"] = (P[m, 5].mean() if m.any() else float("nan"), int(m.sum()))
        res["AUC V_recv -> episode success"] = auc(P[:, 3], P[:, 5])
    if shots:
        S = np.array(shots)
        res["dribble-shoot decisions"] = len(S)
        for b in (1, 0):
            m = S[:, 1] == b
            res[f"step goal | Vshoot bit={b}"] = (S[m, 2].mean() if m.any() else float("nan"), int(m.sum()))
            e = m & (S[:, 3] == 1)
            res[f"goal | step ended (not time_cap), Vshoot bit={b}"] = (S[e, 2].mean() if e.any() else float("nan"), int(e.sum()))
            res[f"episode success | Vshoot bit={b}"] = (S[m, 4].mean() if m.any() else float("nan"), int(m.sum()))
        res["AUC V_shoot -> step goal"] = auc(S[:, 0], S[:, 2])
        res["AUC V_shoot -> episode success"] = auc(S[:, 0], S[:, 4])
    return res


def print_rows(result: dict) -> None:
    for key, val in result.items():
        print(f"  {key:45s} {val:.3f}" if isinstance(val, float) else f"  {key:45s} {val}")


def analyze_trees(path, env, team, seed) -> None:
    """``--analyze``: the bounds of ``_gate_tables`` on the trees that ``collect_tree`` saved to ``path``."""
    thr = [TH["pass"]] * 4 + [TH["shot"]] + [TH["recv"]] * 4
    for name, n_values in (("configured thresholds", 9), ("without the receivers' values (32 states)", 5)):
        print(name)
        print_rows(table_bounds(path, thr, n_values=n_values))
    d = np.load(path)
    F = d["F0"] if "F0" in d else start_features(env, team, len(d["success"]), seed)
    print("modules' 39 continuous input features at decision 0 (finer than the 9 values):")
    for key, val in knn_bounds(F, d["success"].astype(float)).items():
        print(f"  {key:45s} {val[0]:.3f} / {val[1]:.3f}")
    print("the 9 values at decision 0, same kNN:")
    for key, val in knn_bounds(d["V0"], d["success"].astype(float)).items():
        print(f"  {key:45s} {val[0]:.3f} / {val[1]:.3f}")
    inputs = {"the raw 9 values": ("V0", "V1"), "the modules' 39 features": ("F0", "F1"),
              "the passer's observation and the 39 features": ("O0", "F0", "O1", "F1"),
              "those and the simulator's whole state": ("O0", "F0", "W0", "O1", "F1", "W1")}
    for name, keys in inputs.items():
        if not all(k in d for k in keys):   # trees collected before they held these inputs
            continue
        h = len(keys) // 2
        X0 = np.concatenate([d[k] for k in keys[:h]], axis=-1)
        X1 = np.concatenate([d[k] for k in keys[h:]], axis=-1)
        print(f"gate learned over {name} (gradient-boosted trees, 4 folds):")
        print_rows(learned_bounds(d["success"], X0, X1))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "configs" / "offense5on4.yaml"))
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--policy", default="all",
                    help="all | random | a policy name (see --list) | oracleN[:CONT] | fairN[:CONT]")
    ap.add_argument("--seeds", default="eval", choices=("eval", "train"),
                    help="eval: mas eval's seeds; train: training seeds (for choosing t without peeking)")
    ap.add_argument("--noise-samples", type=int, default=8, help="shot-noise draws per sequence (fairN)")
    ap.add_argument("--collect", metavar="NPZ", help="collect the two-decision trees of --trials episodes")
    ap.add_argument("--analyze", metavar="NPZ", help="best binarized gate tables on collected trees")
    ap.add_argument("--mismatch", action="store_true", help="gate's reconstructed V_receive vs receivers' own views")
    ap.add_argument("--sigma", type=float, default=0.05, help="jitterN: start-scene jitter (m, rad)")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--check-replay", type=int, default=0, metavar="N")
    ap.add_argument("--diagnostics", action="store_true")
    args = ap.parse_args(argv)

    config = load_config(args.config, [f"algo.pretrain.cache={ROOT / 'runs' / 'cache'}"])
    t = config.algo.thresholds
    TH.update({"pass": t.pass_value, "shot": t.shot_value, "recv": t.receive_value})
    P = policies()
    if args.list:
        print("\n".join(["random"] + list(P)))
        return
    snap, path, _ = load_or_pretrain(config, log=lambda m: print(m, file=sys.stderr))
    env = make_env(config.game)
    team = make_team(config.algo, env, snap, TabularGate)
    seed = config.seed
    print(f"modules {path}; thresholds {TH}; seed {seed}; trials {args.trials}; seeds {args.seeds}")
    t0 = time.time()
    if args.check_replay:
        bad = check_replay(env, team, args.check_replay, seed)
        print(f"replay check: {bad} of {args.check_replay} episodes differ")
    if args.diagnostics:
        for mode in ("random", "shoot"):
            print(json.dumps(diagnostics(env, team, args.trials, seed, mode), indent=1, default=float))
    if args.mismatch:
        print(json.dumps(view_mismatch(env, team, args.trials, seed), indent=1, default=float))
    if args.collect:
        collect_tree(env, team, args.trials, seed, args.collect)
        print(f"collected {args.trials} episodes -> {args.collect}")
    if args.analyze:
        analyze_trees(args.analyze, env, team, seed)
    if args.policy.startswith("jitter"):
        name, _, cont = args.policy.partition(":")
        depth = int(name[len("jitter"):])
        cont_f = {"shoot": p_shoot, **P}[cont or "shoot"]
        r = jitter_oracle(env, team, args.trials, seed, depth, cont_f, args.noise_samples, args.sigma)
        print(f"{args.policy} sigma={args.sigma}: " + json.dumps(r))
    elif args.policy.startswith("fair"):
        name, _, cont = args.policy.partition(":")
        depth = int(name[len("fair"):])
        cont_f = {"shoot": p_shoot, **P}[cont or "shoot"]
        r = fair_oracle(env, team, args.trials, seed, depth, cont_f, args.noise_samples)
        print(f"{args.policy:28s} " + json.dumps(r))
    elif args.policy.startswith("oracle"):
        name, _, cont = args.policy.partition(":")
        depth = int(name[len("oracle"):])
        cont_f = {"shoot": p_shoot, **P}[cont or "shoot"]
        r = oracle(env, team, args.trials, seed, depth, cont_f)
        print(f"{args.policy:28s} " + json.dumps(r))
    elif args.policy:
        names = ["random"] + list(P) if args.policy == "all" else args.policy.split(",")
        print(f"{'policy':28s} {'success':>8s} {'failure':>8s} {'draw':>7s} {'passes/ep':>9s} {'dec/ep':>7s} {'shoot%':>7s}")
        for name in names:
            r = eval_policy(env, team, None if name == "random" else P[name], args.trials, seed, args.seeds)
            print(f"{name:28s} {r['success']:8.3f} {r['failure']:8.3f} {r['draw']:7.3f} {r['passes/ep']:9.2f} "
                  f"{r['decisions/ep']:7.2f} {r['shoot_share']:7.2f}", flush=True)
    env.close()
    print(f"[{time.time() - t0:.0f} s]")


if __name__ == "__main__":
    main()
