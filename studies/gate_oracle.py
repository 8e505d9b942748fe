"""Fig. 7 stage 3: how much of the gap is the gate's, how much the information (oracles told the side)?

In stage 3 the interceptor picks a side at random every trial, and the passer's gate has to find out which
from the trial's own transitions. This diagnostic trains ``configs/pass3on1_multi_schedule.yaml`` up to
the end of stage 2, then plays the same stage 3 (same trials, same action stream) once per mode, from
that one snapshot:

    gate      the configured learner, untouched (its stage 3 is the plain run's, bit for bit)
    learning  an oracle assigns each trial's transitions to the side's own module at the end of the trial;
              the gate acts as configured
    acting    the passer acts on the side's own module alone from the trial's first step (the gate is
              restricted to it); the gate assigns the trial's transitions as configured
    both      both of the above
    reveal@K  (``--reveal-at K``) the gate as configured, but from the trial's K-th decision on the passer
              acts on the side's own module: what knowing the side K-1 decisions late is worth

A side's own module is the one the ``gate`` mode's end-of-trial assignment gave most of that side's
stage-3 trials; a seed whose two sides share a module is left out of the oracle modes. The oracle knows
the side before the trial starts, which the passer cannot: the interceptor starts facing the ball with
its bearing spread by the start noise, and its side shows in the passer's state only once it has moved.
``--timeline`` replays the ``gate`` mode (seeds with a module per side) through the Python path
(``ModularAgent.compiled = False``; the outcomes are checked equal to the compiled ones) and prints, per
decision of a trial, the mean responsibility the mixture gives the side's own module and how often the
action taken is not that module's greedy one: how fast the evidence comes in; and what the trial's first
transitions (s, a, s', duration) tell of its side at all (``separability``, beside shuffled sides).

    mas study gate_oracle [--seeds 8] [--workers 2] [--timeline] [--reveal-at K ...] [--set KEY=VALUE]
"""
from __future__ import annotations

import argparse
import copy
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from trainers.reproduce.common import run_parallel

CONFIG = ROOT / "configs" / "pass3on1_multi_schedule.yaml"
MODES = ("gate", "learning", "acting", "both")
SIDES = ("right", "left")
DECISIONS = 10   # timeline length


def _team(config, env, seed, snapshot=None):
    from trainers.algorithms.modular.team import TabularTeam
    team = TabularTeam(env, config.algo.learners, seed)
    if snapshot is not None:
        team.load(copy.deepcopy(snapshot[0]))
        team.set_rng_state(copy.deepcopy(snapshot[1]))
    return team


def _stage3(config, env, seed, snapshot, mode, own, timeline=False, reveal_at=None):
    """Play stage 3 from ``snapshot`` in ``mode``; returns (per trial: side, success, the module the trial's
    transitions went to, the module selected at its end), and with ``timeline`` (or ``reveal_at``) per
    trial the decisions' (own responsibility, off own greedy) and the transitions (s, a, s' (-1 at the
    end), tau) the agent observed. With ``reveal_at`` K (``mode`` "gate", Python path) the passer
    acts on the side's own module from the trial's K-th decision on (epsilon-greedy as the selected module
    does), on the gate's choice before it."""
    from mas.selection import mixture_weights
    from trainers.seeding import episode_seed

    team = _team(config, env, seed, snapshot)
    agent = team.agents["passer_0"]
    stage = int(config.game.options.get("schedule_stage", 250))
    current, assigned, decisions, seen = {"own": None}, [None, None], [], []
    end_episode, act, observe = agent.end_episode, agent.act, agent.observe

    def end():   # the learning oracle: the held transitions go to the side's own module
        assigned[1] = agent.selected
        if mode in ("learning", "both"):
            agent.restrict([current["own"]])
        elif mode == "acting":
            agent.restrict(None)
        assigned[0] = end_episode()
        if mode in ("learning", "both"):
            agent.restrict(None)
        return assigned[0]

    def traced_act(s, epsilon=0.0, rng=None):
        weights = mixture_weights(agent._window.scores(), agent._candidates(), agent.temperature)
        if reveal_at is not None and len(decisions[-1]) + 1 >= reveal_at:
            action = agent.modules[current["own"]].planner.epsilon_greedy(s, epsilon, rng)   # act's draws
        else:
            action = act(s, epsilon, rng)
        q = np.asarray(agent.modules[current["own"]].planner.q_values(s))
        decisions[-1].append((weights[current["own"]], bool(q[action] < q.max())))
        return action

    def traced_observe(s, a, r, s2, tau=1.0, done=False):
        seen[-1].append((s, a, -1 if done or s2 is None else s2, tau))
        return observe(s, a, r, s2, tau, done)

    agent.end_episode = end
    if timeline or reveal_at is not None:
        agent.compiled, agent.act, agent.observe = False, traced_act, traced_observe
    trials = []
    for k in range(2 * stage, config.trials):
        es = episode_seed(seed, k)
        env.reset(seed=es, options={"trial": k})   # the side this trial will draw (the reset is seeded)
        side = env.side
        current["own"] = own.get(side, 0)
        if mode in ("acting", "both"):
            agent.restrict([current["own"]])
        decisions.append([])
        seen.append([])
        stats = team.play_episode(env, es, options={"trial": k})
        trials.append((side, stats.outcome == "success", *assigned))
    return trials, (decisions, seen)


def separability(sides: list[str], transitions: list[list[tuple]], position: int) -> tuple[float, float]:
    """How well the ``position``-th transition of a trial (s, a, s', tau) tells its side: the share of
    trials whose (s, a, s') no trial of the other side had, and the mean over the (s, a, s') both sides had
    (weighted by trials) of the AUC of tau between the sides, folded to >= 0.5. Both are biased upwards by
    rare keys; compare them with the same sides shuffled."""
    keys: dict[tuple, dict[str, list[float]]] = {}
    for side, trial in zip(sides, transitions):
        if len(trial) > position:
            s, a, s2, tau = trial[position]
            keys.setdefault((s, a, s2), {"right": [], "left": []})[side].append(tau)
    total = sum(len(v["right"]) + len(v["left"]) for v in keys.values())
    alone = sum(len(v["right"]) + len(v["left"]) for v in keys.values() if not (v["right"] and v["left"]))
    aucs, weights = [], []
    for v in keys.values():
        if v["right"] and v["left"]:
            r, l = np.array(v["right"])[:, None], np.array(v["left"])[None, :]
            auc = float((r > l).mean() + 0.5 * (r == l).mean())
            aucs.append(max(auc, 1.0 - auc))
            weights.append(len(v["right"]) + len(v["left"]))
    return (alone / total if total else float("nan"),
            float(np.average(aucs, weights=weights)) if aucs else float("nan"))


def run_seed(seed: int, timeline: bool, overrides: list[str], reveal_at: tuple[int, ...] = ()) -> dict:
    """Stages 1-2 once, then stage 3 in every mode; a worker-process entry point."""
    from trainers.config import load_config
    from trainers.games import make_env
    from trainers.seeding import episode_seed

    config = load_config(str(CONFIG), ["logging.tensorboard=false", *overrides])
    env = make_env(config.game)
    team = _team(config, env, seed)
    stage = int(config.game.options.get("schedule_stage", 250))
    for k in range(2 * stage):
        team.play_episode(env, episode_seed(seed, k), options={"trial": k})
    snapshot = (team.export(), team.rng_state())
    out = {"modules": len(team.agents["passer_0"].modules)}
    gate, _ = _stage3(config, env, seed, snapshot, "gate", {})
    out["sides"] = [side for side, *_ in gate]
    out["gate"], out["gate_assigned"] = [t[1] for t in gate], [t[2] for t in gate]
    counts = {side: Counter(m for s, _, m, _ in gate if s == side and m is not None) for side in SIDES}
    own = {side: c.most_common(1)[0][0] for side, c in counts.items() if c}
    out["own"], out["separate"] = own, out["modules"] == 2 and len(own) == 2 and own["right"] != own["left"]
    for mode in MODES[1:]:
        if out["separate"]:
            trials = _stage3(config, env, seed, snapshot, mode, own)[0]
            out[mode] = [t[1] for t in trials]
            out[f"{mode}_assigned"], out[f"{mode}_selected"] = [t[2] for t in trials], [t[3] for t in trials]
    if timeline and out["separate"]:
        traced, (decisions, seen) = _stage3(config, env, seed, snapshot, "gate", own, timeline=True)
        if [t[1] for t in traced] != out["gate"]:
            raise RuntimeError(f"seed {seed}: the Python path's stage 3 differs from the compiled one")
        out["decisions"], out["transitions"] = decisions, seen
    for k in reveal_at if out["separate"] else ():
        out[f"reveal@{k}"] = [t[1] for t in _stage3(config, env, seed, snapshot, "gate", own, reveal_at=k)[0]]
    return out


def _columns_mean(rows: list[tuple[float, float]]) -> list[float]:
    """The mean of each column over its defined (not nan) entries; nan where it has none."""
    cols = np.array(rows, dtype=float).reshape(-1, 2).T
    return [float(c[~np.isnan(c)].mean()) if (~np.isnan(c)).any() else float("nan") for c in cols]


def paired(a: np.ndarray, b: np.ndarray) -> str:
    d = a - b
    se = d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else float("nan")
    return f"{d.mean():+5.1f} (se {se:.1f})"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8, help="seeds 0..K-1 (8)")
    parser.add_argument("--workers", type=int, default=2, help="processes (2)")
    parser.add_argument("--timeline", action="store_true", help="also the gate's evidence per decision")
    parser.add_argument("--reveal-at", type=int, nargs="+", default=[], metavar="K",
                        help="also: the passer told the side at the trial's K-th decision (slow: Python path)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a key of the config (e.g. trials=20 for a quick check)")
    args = parser.parse_args(argv)
    if min(args.seeds, args.workers, *args.reveal_at) < 1:
        parser.error("--seeds, --workers and --reveal-at must be >= 1")
    runs = run_parallel(run_seed, [(seed, args.timeline, args.set, tuple(args.reveal_at))
                                  for seed in range(args.seeds)], args.workers)
    kept = [r for r in runs if r["separate"]]
    print(f"Fig. 7 multi + schedule, stage 3 success %, {args.seeds} seeds ({len(kept)} with a module per side "
          "for the oracle modes); paired against the gate on the same seeds")
    gate_all = np.array([100 * np.mean(r["gate"]) for r in runs])
    print(f"  {'gate':9s} {gate_all.mean():5.1f}  (all seeds)")
    if kept:
        gate = np.array([100 * np.mean(r["gate"]) for r in kept])
        for mode in (*MODES[1:], *(f"reveal@{k}" for k in args.reveal_at)):
            rate = np.array([100 * np.mean(r[mode]) for r in kept])
            print(f"  {mode:9s} {rate.mean():5.1f}  {paired(rate, gate)}")
    if args.timeline and kept:
        print("the gate's evidence per decision of a stage-3 trial (the seeds with a module per side): mean "
              "responsibility of the side's own module, share of actions that are not its greedy one "
              "(exploration included)")
        for i in range(DECISIONS):
            rows = [d[i] for r in kept for d in r["decisions"] if len(d) > i]
            w, off = np.mean([x[0] for x in rows]), np.mean([x[1] for x in rows])
            print(f"  decision {i + 1:2d}: own {w:.2f}  off {off:.2f}  (n {len(rows)})")
        print("what a trial's first transitions (s, a, s', tau) say of its side, per seed's modules, pooled: "
              "share of trials whose (s, a, s') the other side never had; AUC of tau within the (s, a, s') both "
              "had; each beside the same with the sides shuffled within the seed")
        shuffle = np.random.default_rng(0)
        for i in range(DECISIONS // 2):
            real = [separability(r["sides"], r["transitions"], i) for r in kept]
            null = [separability(list(shuffle.permutation(r["sides"])), r["transitions"], i) for r in kept]
            (a, auc), (a0, auc0) = _columns_mean(real), _columns_mean(null)
            print(f"  transition {i + 1}: one side only {a:.2f} (shuffled {a0:.2f})  tau AUC {auc:.2f} "
                  f"(shuffled {auc0:.2f})")


if __name__ == "__main__":
    main()
