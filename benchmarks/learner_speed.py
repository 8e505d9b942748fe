"""Learner speed in the Fig. 7 runs: learner time as a fraction of env time, and the Fig. 7 wall time.

1. One run of ``configs/pass3on1_multi_schedule.yaml`` in this process (``--trials``, default the
   config's 750): per trial, the learner time (discretising, action selection, model update,
   prioritized-sweeping planning, module selection and assignment, the between-episode replan)
   and the env time (everything else in ``TabularTeam.play_episode``: reset, physics, sensors),
   both measured in the same run. Target: learner / env <= 5 %.
2. The wall time of the four Fig. 7 runs (one seed each) on ``--workers`` processes (default 2),
   as ``mas reproduce fig7 --seeds 1`` runs them (TensorBoard off). Target: <= 2 minutes on 2 cores.

    python benchmarks/learner_speed.py [--trials N] [--workers 2] [--skip-fig7]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from trainers.config import load_config  # noqa: E402
from trainers.games import make_env  # noqa: E402
from trainers.tabular import TabularTeam, episode_seed  # noqa: E402


def learner_fraction(trials: int | None) -> None:
    config = load_config(ROOT / "configs" / "pass3on1_multi_schedule.yaml")
    n = trials or config.trials
    env = make_env(config.game)
    team = TabularTeam(env, config.algo.learners, config.seed)
    learner = env_s = 0.0
    steps = 0
    start = time.perf_counter()
    for k in range(n):
        stats = team.play_episode(env, episode_seed(config.seed, k), options={"trial": k})
        learner += stats.learner_s
        env_s += stats.env_s
        steps += stats.steps
    wall = time.perf_counter() - start
    env.close()
    print(f"learner vs env, {n} trials of pass3on1_multi_schedule (one process):")
    print(f"  env time per trial      {1e3 * env_s / n:8.2f} ms   ({steps / n:.1f} decisions per trial)")
    print(f"  learner time per trial  {1e3 * learner / n:8.2f} ms")
    print(f"  learner / env           {learner / env_s:8.2%}   (target <= 5 %)")
    print(f"  wall                    {wall:8.1f} s")


def fig7_wall(workers: int) -> None:
    from trainers.reproduce import fig7
    from trainers.reproduce.common import run_parallel, train_one

    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(str(fig7.config_path(name)), ["logging.tensorboard=false"], 0, f"{tmp}/{name}")
                for name in fig7.NAMES]
        start = time.perf_counter()
        run_parallel(train_one, jobs, workers)
        wall = time.perf_counter() - start
    print(f"four Fig. 7 runs, one seed each, {workers} processes: {wall:.1f} s   (target <= 120 s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, help="trials of the learner-fraction run (default: the config's)")
    parser.add_argument("--workers", type=int, default=2, help="processes for the Fig. 7 wall time (2)")
    parser.add_argument("--skip-fig7", action="store_true", help="only the learner fraction")
    args = parser.parse_args()
    learner_fraction(args.trials)
    if not args.skip_fig7:
        fig7_wall(args.workers)


if __name__ == "__main__":
    main()
