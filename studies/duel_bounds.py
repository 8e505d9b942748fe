"""Table 1: can a side that switches between its two modules beat one fixed to a module, here?

Table 1 wants, in each asymmetric row, the side free to switch between LM0 and LM1 to have the higher
success rate against the side fixed to one module. This diagnostic asks whether that is reachable in
this game at all: against the opponent's module m (fixed, frozen), how well does a side do that keeps
learning against it (a best response, as far as tabular learning finds one in ``--learn`` trials)?

1. Train ``configs/duel1v1.yaml`` (``--seed``, ``--trials``, in this process), or take ``--run RUN_DIR``.
2. For each side X and each module m of the other side Y: load the trained tables, restrict Y to m and
   freeze it, let X go on learning (its own modules, unrestricted) for ``--learn`` trials, then play
   ``--eval`` greedy trials (both frozen) and report X's success. Also the trained tables as they are,
   in the same rows (``mas eval``'s Table 1 rows, without further learning).
3. The trained passer fixed to each module against the game's scripted interceptor (left, right,
   random side): how often a blocker that commits to a side before the kick intercepts.

"success" is the passer's (the ball reached a receiver); the interceptor's success is the passer's
failure (it touched the ball); the rest are draws.

    mas study duel_bounds [--seed 0] [--trials 1500] [--learn 600] [--eval 300] [--run RUN_DIR]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mas
from trainers.algorithms.modular.team import TabularTeam
from trainers.config import load_config
from trainers.games import make_env
from trainers.reproduce.common import train_one
from trainers.seeding import episode_seed, eval_episode_seed

ROOT = Path(__file__).resolve().parents[1]

PASSER, INTERCEPTOR = "passer_0", "interceptor_0"


def rates(team: TabularTeam, env, trials: int, seed: int, first_trial: int) -> dict[str, float]:
    """Greedy play with learning off: outcome rates over ``trials`` evaluation episodes."""
    team.set_learning(False)
    eps = {name: 0.0 for name in team.agents}
    counts = {"success": 0, "failure": 0, "draw": 0}
    for k in range(trials):
        stats = team.play_episode(env, eval_episode_seed(seed, k), options={"trial": first_trial + k}, epsilon=eps)
        counts[stats.outcome] += 1
    return {k: v / trials for k, v in counts.items()}


def best_response(tables: dict, config, env, learner: str, fixed: str, module: int, learn: int, trials: int,
                  seed: int) -> dict:
    """``learner`` goes on learning against ``fixed`` restricted to ``module`` and frozen, then both play greedy."""
    team = TabularTeam(env, config.algo.learners, seed)
    team.load(tables)
    team.agents[fixed].restrict([module])
    before = rates(team, env, trials, seed, config.trials)
    team.load(tables)                                  # fresh copies: evaluation froze both
    team.agents[fixed].restrict([module])
    team.agents[fixed].learning = False
    team.agents[learner].learning = True
    for k in range(learn):
        team.play_episode(env, episode_seed(seed + 1000, k), options={"trial": config.trials + k})
    after = rates(team, env, trials, seed, config.trials + learn)
    key = "success" if learner == PASSER else "failure"
    return {"learner": learner, "fixed": f"{fixed}=LM{module}", "learner_success_trained": before[key],
            "learner_success_after_learning": after[key], "after": after,
            "learner_modules": team.agents[learner].n_modules}


def scripted(tables: dict, config, module: int, side: str, trials: int, seed: int) -> dict[str, float]:
    """The trained passer fixed to ``module`` against the game's scripted interceptor blocking ``side``."""
    game = config.game.model_copy(update={"options": {**config.game.options, "interceptor": side}})
    env = make_env(game)
    try:
        team = TabularTeam(env, {PASSER: config.algo.learners[PASSER]}, seed)
        team.load({PASSER: tables[PASSER]})
        team.agents[PASSER].restrict([module])
        return rates(team, env, trials, seed, config.trials)
    finally:
        env.close()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=1500, help="duel training trials (the config's 1500)")
    ap.add_argument("--learn", type=int, default=600, help="further learning trials against the fixed module")
    ap.add_argument("--eval", type=int, default=300, help="greedy evaluation trials per row")
    ap.add_argument("--run", help="a finished duel1v1 run folder to use instead of training one")
    args = ap.parse_args(argv)
    config = load_config(ROOT / "configs" / "duel1v1.yaml", [f"seed={args.seed}", f"trials={args.trials}",
                                                             "logging.tensorboard=false"])
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        run = args.run or train_one(str(ROOT / "configs" / "duel1v1.yaml"),
                                    [f"trials={args.trials}", "logging.tensorboard=false"], args.seed, f"{tmp}/duel")
        tables = mas.load(Path(run) / "tables.mas")["learners"]
    n = {name: len(snap["modules"]) for name, snap in tables.items()}
    print(f"duel1v1 seed {args.seed}, {args.trials} trials: modules {n} ({time.perf_counter() - t0:.0f} s)")
    env = make_env(config.game)
    try:
        print(f"{'learner':14s} {'against':18s} {'trained':>8s} {'+learning':>10s}  outcome rates after")
        for learner, fixed in ((INTERCEPTOR, PASSER), (PASSER, INTERCEPTOR)):
            for module in range(n[fixed]):
                r = best_response(tables, config, env, learner, fixed, module, args.learn, args.eval, args.seed)
                print(f"{learner:14s} {r['fixed']:18s} {r['learner_success_trained']:8.1%} "
                      f"{r['learner_success_after_learning']:10.1%}  " +
                      " ".join(f"{k} {v:.1%}" for k, v in r["after"].items()), flush=True)
    finally:
        env.close()
    print("the trained passer, fixed to one module, against the scripted interceptor (greedy):")
    for module in range(n[PASSER]):
        for side in ("left", "right", "random"):
            r = scripted(tables, config, module, side, args.eval, args.seed)
            print(f"  passer LM{module} vs scripted {side:6s}: " + " ".join(f"{k} {v:.1%}" for k, v in r.items()),
                  flush=True)
    print(f"[{time.perf_counter() - t0:.0f} s]")


if __name__ == "__main__":
    main()
