"""5-on-4 gate training speed: N trials of `algo: gate` learning (modules pretrained beforehand, cached).

Single process, no logging. Prints wall time, trials/s, frames/s, and per trial the env time (reset +
step: physics, scripts, observations of all nine agents) vs the learner time (module values and view
reconstruction at every decision, gate action selection, the end-of-episode Q updates and the
circulation among the five gate copies), and the learner's share.

    python benchmarks/gate_speed.py [--trials 1000] [--config configs/offense5on4.yaml]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from trainers.config import load_config  # noqa: E402
from trainers.experiments import gate as G  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--config", default=str(ROOT / "configs" / "offense5on4.yaml"))
    args = ap.parse_args()
    config = load_config(args.config)
    t = time.perf_counter()
    env, team, _, path, trained = G.build(config)
    print(f"modules {'pretrained' if trained else 'loaded'} ({path}) in {time.perf_counter() - t:.1f} s")
    timing: dict = {}
    frames = 0
    start = time.perf_counter()
    for k in range(args.trials):
        rng = np.random.default_rng((config.seed, k, G.GATE_STREAM))
        frames += G.play(env, team, config.seed + k, rng, config.algo.epsilon, learn=True, timing=timing)["frames"]
    wall = time.perf_counter() - start
    env.close()
    e, l = timing["env_s"], timing["learner_s"]
    print(f"{args.trials} trials in {wall:.1f} s ({args.trials / wall:.1f} trials/s, {frames / wall:.0f} frames/s, "
          f"{frames / args.trials:.0f} frames/trial)")
    print(f"per trial: env {1e3 * e / args.trials:.2f} ms, learner {1e3 * l / args.trials:.3f} ms, "
          f"other {1e3 * (wall - e - l) / args.trials:.3f} ms; learner share {100 * l / wall:.2f} %")


if __name__ == "__main__":
    main()
