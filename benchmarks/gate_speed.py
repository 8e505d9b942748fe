"""5-on-4 gate training speed: N trials of `algo: gate` learning, the env's share against the learner's.

Single process, no logging (modules pretrained beforehand, cached). Prints wall time, trials/s,
frames/s, and per trial the env time (reset + step: physics, scripts, observations of all nine agents)
against the rest, the learner's (module values and view reconstruction at every decision, gate action
selection, the end-of-episode Q updates and the circulation among the five gate copies), and the
learner's share.

    python benchmarks/gate_speed.py [--trials 1000] [--config configs/offense5on4.yaml]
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
from trainers.registry import get_algo  # noqa: E402


def timed(env) -> dict:
    """Time ``env.reset`` and ``env.step`` of this env instance (the learner's time is the rest)."""
    spent = {"env_s": 0.0}
    for name in ("reset", "step"):
        method = getattr(env, name)

        def wrapper(*args, _method=method, **kwargs):
            t = time.perf_counter()
            try:
                return _method(*args, **kwargs)
            finally:
                spent["env_s"] += time.perf_counter() - t

        setattr(env, name, wrapper)
    return spent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--config", default=str(ROOT / "configs" / "offense5on4.yaml"))
    args = ap.parse_args()
    config = load_config(args.config, [f"algo.pretrain.cache={ROOT / 'runs' / 'cache'}", "algo.image_every=0"])
    gate = get_algo(config.algo.name)
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        shared = gate.setup(config, Path(tmp))
    print(f"modules ready in {time.perf_counter() - t:.1f} s")
    env = gate.make_env(config, playing=True)
    player = gate.local(config, env, shared)
    spent = timed(env)
    frames = 0
    start = time.perf_counter()
    for k in range(args.trials):
        frames += player.play(env, k)[1]["frames"]
    wall = time.perf_counter() - start
    env.close()
    e = spent["env_s"]
    print(f"{args.trials} trials in {wall:.1f} s ({args.trials / wall:.1f} trials/s, {frames / wall:.0f} frames/s, "
          f"{frames / args.trials:.0f} frames/trial)")
    print(f"per trial: env {1e3 * e / args.trials:.2f} ms, learner and loop {1e3 * (wall - e) / args.trials:.3f} ms; "
          f"their share {100 * (wall - e) / wall:.2f} %")


if __name__ == "__main__":
    main()
