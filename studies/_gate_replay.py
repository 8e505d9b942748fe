"""The replay half of ``gate_bounds.py``: bounds and trees built by playing the same 5-on-4 episode again.

A reset with the same env seed followed by the same action prefix reproduces a state bit for bit
(``check_replay``), so every behaviour can be tried from it (``rollout``). Built on that: the oracles
(``oracle``: knowing the episode's future; ``fair_oracle``: not knowing the shot noise;
``jitter_oracle``: knowing the start scene only roughly) and the two-decision trees that
``_gate_tables.py`` analyzes offline (``collect_tree``, with what a gate could see at each decision:
the 9 values, ``module_features``, the passer's observation and ``world_view``). Imported by
``gate_bounds.py``; not a study itself (``mas study`` skips ``_`` names).
"""
from __future__ import annotations

import copy
import itertools
from collections import Counter

import numpy as np

from trainers.seeding import eval_episode_seed
from trainers.algorithms.gate.behaviours import ACTIONS, SHOOT


def p_shoot(v):
    """The continuation after the tried behaviours: always dribble-shoot, whatever the values."""
    return SHOOT


def world_view(env, infos, passer):
    """The simulator's whole state in the passer's frame, beyond what it observes: for the passer, its
    receivers in receiver order, the defenders nearest first and the ball, each body's heading, x, y,
    vx, vy and turn rate relative to the passer; then the passer's own field pose (63 numbers)."""
    from envs.offense5on4 import AGENT_BODY, BALL, DEF
    s = np.array(env.world.s, dtype=float)            # rows: heading, x, y, vx, vy, turn rate
    i = AGENT_BODY[passer]
    th, x, y = s[i, :3]
    c, sn = np.cos(th), np.sin(th)
    others = [AGENT_BODY[a] for a in infos[passer]["receivers"]]
    others += sorted(DEF, key=lambda j: (s[j, 1] - x) ** 2 + (s[j, 2] - y) ** 2)
    rows = s[[i] + others + [BALL]]
    dx, dy, vx, vy = rows[:, 1] - x, rows[:, 2] - y, rows[:, 3], rows[:, 4]
    rel = np.stack([(rows[:, 0] - th + np.pi) % (2 * np.pi) - np.pi, c * dx + sn * dy, -sn * dx + c * dy,
                    c * vx + sn * vy, -sn * vx + c * vy, rows[:, 5]], 1)
    return np.concatenate([rel.ravel(), [x, y, th]])


def rollout(env, team, seed, prefix, cont, trace=False, noise_seed=None):
    """Reset with env seed ``seed``, play the actions ``prefix``, then ``cont`` (policy on raw values)
    to the end. Returns (outcome, n_decisions, trace of (values, action, the passer's observation,
    ``world_view``) if asked, final world state, passes).
    ``noise_seed``: after the reset (the scene is drawn by then) the env's generator, whose only later
    use is the shots' aim errors (sensor noise is off), is replaced by ``default_rng(noise_seed)``:
    the same scene with other shot-noise draws."""
    obs, infos = env.reset(seed=seed)
    if noise_seed is not None:
        env._np_random = np.random.default_rng(noise_seed)
    k = 0
    tr = []
    info = {}
    while env.agents:
        p = next(a for a in env.agents if infos[a]["passer"])
        v = team.behaviours.values(obs[p], True) if (k >= len(prefix) or trace) else None
        a = prefix[k] if k < len(prefix) else int(cont(v))
        if trace:
            tr.append((v, a, obs[p].copy(), world_view(env, infos, p)))
        obs, _, _, _, infos = env.step({ag: (a if ag == p else 0) for ag in env.agents})
        info = infos[p]
        k += 1
    return info["outcome"], k, tr, np.array(env.world.s, dtype=float).copy(), int(info["passes"])


def check_replay(env, team, trials, seed):
    """Replays of (seed, action sequence) from reset must match the original exactly."""
    bad = 0
    rng = np.random.default_rng(7)
    for k in range(trials):
        es = eval_episode_seed(seed, k)
        acts = [int(x) for x in rng.integers(5, size=40)]
        o1, n1, _, s1, _ = rollout(env, team, es, acts, p_shoot)
        o2, n2, _, s2, _ = rollout(env, team, es, acts[:n1], p_shoot)
        if o1 != o2 or n1 != n2 or not np.array_equal(s1, s2):
            bad += 1
    return bad


def oracle(env, team, trials, seed, depth, cont):
    """At each decision along the continuation's trajectory, try every behaviour sequence of length
    ``depth`` then ``cont``; success if any scores (see the module docstring)."""
    out = Counter()
    where = Counter()   # at which decision index the first successful branch was found
    first_action = Counter()
    combos = list(itertools.product(range(5), repeat=depth))
    for k in range(trials):
        es = eval_episode_seed(seed, k)
        base_out, n, tr, _, _ = rollout(env, team, es, [], cont, trace=True)
        base_actions = [a for _, a, *_ in tr]
        if base_out == "success":
            out["success"] += 1
            where["cont itself"] += 1
            continue
        found = None
        for d in range(n):
            pre = base_actions[:d]
            for c in combos:
                if tuple(base_actions[d:d + depth]) == c:
                    continue  # that is the continuation's own trajectory: known not to score
                o, *_ = rollout(env, team, es, pre + list(c), cont)
                if o == "success":
                    found = (d, c)
                    break
            if found:
                break
        if found:
            out["success"] += 1
            where[f"decision {found[0]}"] += 1
            first_action[found[1][0]] += 1
        else:
            out[base_out] += 1
    n = trials
    return {"success": out["success"] / n, "failure": out["failure"] / n, "draw": out["draw"] / n,
            "found_at": dict(where), "first_branch_action": {ACTIONS[a]: c for a, c in sorted(first_action.items())}}


def fair_oracle(env, team, trials, seed, depth, cont, samples):
    """Open-loop planner that knows the full start state but not the shot noise: for each episode, the
    best over all 5**depth first-decision sequences (then ``cont``) of the success rate over
    ``samples`` shot-noise draws; the mean of that max is its success rate (an upper bound for gates
    that decide the first ``depth`` behaviours and then follow ``cont``)."""
    combos = list(itertools.product(range(5), repeat=depth))
    best, base, best_seq = [], [], Counter()
    for k in range(trials):
        es = eval_episode_seed(seed, k)
        scores = []
        for c in combos:
            wins = sum(rollout(env, team, es, list(c), cont, noise_seed=(k, j, 0x5EED))[0] == "success"
                       for j in range(samples))
            scores.append(wins / samples)
        base.append(scores[combos.index((SHOOT,) * depth)])
        i = int(np.argmax(scores))
        best.append(scores[i])
        best_seq["+".join(ACTIONS[a] for a in combos[i]) if scores[i] > 0 else "none"] += 1
    return {"success (E max over sequences)": float(np.mean(best)),
            "always-shoot under the same noise draws": float(np.mean(base)),
            "episodes with P(success) > 0 for some sequence": float(np.mean(np.array(best) > 0)),
            "episodes with P(success) >= 0.5 for some sequence": float(np.mean(np.array(best) >= 0.5)),
            "best first sequence": dict(best_seq.most_common(8))}


def jitter_oracle(env, team, trials, seed, depth, cont, samples, sigma):
    """Is the oracle's success structure or chaos? The start scene of each eval episode, read back
    after the reset, replayed through ``reset(options={"scene": ...})`` with every robot and the ball
    moved by N(0, sigma^2) m per axis and headings by N(0, sigma^2) rad (same env seed, so the same
    shot-noise stream); per sequence the success rate over ``samples`` jitters. Reports the bound
    E max over sequences, and how often the unjittered best sequence still scores when jittered."""
    combos = list(itertools.product(range(5), repeat=depth))
    best, keep, base, zero_ok = [], [], [], 0
    for k in range(trials):
        es = eval_episode_seed(seed, k)
        env.reset(seed=es)
        gen = copy.deepcopy(env._np_random)  # the shot-noise stream as the seeded reset leaves it
        st = np.array(env.world.s, dtype=float)
        scene0 = {"offense": [(r[1], r[2], r[0]) for r in st[:5]], "defense": [(r[1], r[2], r[0]) for r in st[5:9]],
                  "ball": (st[9][1], st[9][2])}
        rng = np.random.default_rng((k, 0x7177))

        def run(seq, scene):
            obs, infos = env.reset(seed=es, options={"scene": scene})
            env._np_random = copy.deepcopy(gen)  # a scene reset draws nothing: restore the same stream
            j = 0
            while env.agents:
                p = next(a for a in env.agents if infos[a]["passer"])
                a = seq[j] if j < len(seq) else int(cont(team.behaviours.values(obs[p], True)))
                obs, _, _, _, infos = env.step({ag: (a if ag == p else 0) for ag in env.agents})
                info = infos[p]
                j += 1
            return info["outcome"] == "success"

        orig = [run(list(c), scene0) for c in combos]
        zero_ok += int(orig == [rollout(env, team, es, list(c), cont)[0] == "success" for c in combos])
        scenes = []
        for _ in range(samples):
            jit = lambda r: (r[0] + rng.normal(0, sigma), r[1] + rng.normal(0, sigma), r[2] + rng.normal(0, sigma))  # noqa
            bx, by = scene0["ball"]
            scenes.append({"offense": [jit(r) for r in scene0["offense"]], "defense": [jit(r) for r in scene0["defense"]],
                           "ball": (bx + rng.normal(0, sigma), by + rng.normal(0, sigma))})
        rates = [np.mean([run(list(c), sc) for sc in scenes]) for c in combos]
        best.append(max(rates))
        base.append(rates[combos.index((SHOOT,) * depth)])
        if any(orig):
            keep.append(rates[int(np.argmax(orig))])
    return {"scene replay == seeded reset (episodes)": f"{zero_ok}/{trials}",
            "unjittered oracle success": len(keep) / trials,
            "jittered: E max over sequences": float(np.mean(best)),
            "jittered: always shoot": float(np.mean(base)),
            "P(oracle's sequence scores | jittered)": float(np.mean(keep)) if keep else float("nan")}


def module_features(team, obs):
    """The modules' continuous input features (before binning) on one passer observation: 4 x pass (4),
    shot (3), 4 x reconstructed receive (5): 39 numbers."""
    from mas.estimation import Scene, pass_features, receive_features, shot_features
    L = team.behaviours.layout
    sc = Scene(obs, L)
    f = [x for i in range(4) for x in pass_features(sc, i, L)] + list(shot_features(sc, L))
    f += [x for i in range(4) for x in receive_features(sc.seen_from(i), L)]
    return np.array(f, dtype=float)


def start_features(env, team, trials, seed):
    """``module_features`` at decision 0 of eval episodes 0..trials-1 (trees collected before they held F0)."""
    F = []
    for k in range(trials):
        obs, infos = env.reset(seed=eval_episode_seed(seed, k))
        p = next(a for a in env.agents if infos[a]["passer"])
        F.append(module_features(team, obs[p]))
    return np.array(F, dtype=float)


def collect_tree(env, team, trials, seed, path):
    """All 25 two-decision sequences (then always dribble-shoot) of each episode, exact (the episode's
    own shot-noise draws): success[k, a0, a1], and at decision 0 and at decision 1 after a0 (NaN if a0
    ended the episode) the 9 values (V0[k], V1[k, a0]), the modules' 39 input features (F0, F1), the
    passer's whole observation (O0, O1) and the simulator's state in its frame (``world_view``: W0, W1).
    Saved to ``path`` (npz)."""
    n_obs = env.observation_space(env.possible_agents[0]).shape[0]
    succ = np.zeros((trials, 5, 5), dtype=np.int8)
    V0, F0, O0, W0 = np.zeros((trials, 9)), np.zeros((trials, 39)), np.zeros((trials, n_obs)), np.zeros((trials, 63))
    V1, F1, O1, W1 = (np.full((trials, 5, m), np.nan) for m in (9, 39, n_obs, 63))
    for k in range(trials):
        es = eval_episode_seed(seed, k)
        for a0 in range(5):
            for a1 in range(5):   # the first two decisions' inputs do not depend on a1: traced once
                outcome, n, tr, _, _ = rollout(env, team, es, [a0, a1], p_shoot, trace=a1 == 0)
                succ[k, a0, a1] = outcome == "success"
                if a1 == 0:
                    v, _, ob, w = tr[0]
                    V0[k], O0[k], W0[k], F0[k] = v, ob, w, module_features(team, ob)
                    if n > 1:
                        v, _, ob, w = tr[1]
                        V1[k, a0], O1[k, a0], W1[k, a0], F1[k, a0] = v, ob, w, module_features(team, ob)
                if n == 1:  # a0 ended the episode: a1 is irrelevant
                    succ[k, a0, :] = succ[k, a0, a1]
                    break
    np.savez(path, success=succ, V0=V0, V1=V1, F0=F0, F1=F1, O0=O0, O1=O1, W0=W0, W1=W1)
    return path
