"""Neural gate speed as ratios in one run: torchrl's wrapper against the bare env, neural against tabular training per trial, DQN updates/s, 2 Ray workers against in process.

1. env steps/s through torchrl's ``PettingZooWrapper`` against the bare PettingZoo env, the same
   random actions and seeds, interleaved (target: at most 2x slower). Skipped, with the reason, where
   the wrapper does not take the game.
2. training time per trial, the neural gate (``configs/offense5on4_neural.yaml``: play on the published
   network, the master learns, the next version published and loaded, as the runner does) against the
   tabular gate (its in-process player learning as it plays), the same trials, interleaved rounds
   (target: at most 3x).
3. DQN updates/s on the CPU (batch and network of the config), on a full replay, for the 9 values and
   the raw observation.
4. ``mas train`` of the neural gate in a subprocess on ``--workers 0`` and ``--workers 2`` (default
   schedule), timed from outside: the parent polls the run's ``metrics.jsonl`` and takes the rate
   between a quarter and nine tenths of the trials, so start-up (Ray, imports, workers) is left out
   (target: at least 1.7x).

    python benchmarks/neural_speed.py [--rounds 3] [--trials 100] [--parts 1,2,3,4]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from trainers.config import load_config  # noqa: E402
from trainers.registry import get_algo  # noqa: E402

NEURAL = ROOT / "configs" / "offense5on4_neural.yaml"
TABULAR = ROOT / "configs" / "offense5on4.yaml"
QUIET = [f"algo.pretrain.cache={ROOT / 'runs' / 'cache'}", "algo.image_every=0", "logging.tensorboard=false"]


def env_steps(steps: int, wrapped: bool, seed: int = 0) -> float:
    """Random-action env steps per second of the 5-on-4 game, bare or through PettingZooWrapper."""
    import envs

    env = envs.make("offense5on4_v1", info_format="numeric")   # numeric infos: what the wrapper can take
    rng = np.random.default_rng(seed)
    if wrapped:
        from torchrl.envs import PettingZooWrapper

        env = PettingZooWrapper(env=env, categorical_actions=True)
        env.set_seed(seed)
        td = env.reset()
        t = time.perf_counter()
        for _ in range(steps):
            td = env.rand_step(td)
            if td["next", "done"].any():
                td = env.reset()
            else:
                td = env.step_mdp(td) if hasattr(env, "step_mdp") else td["next"]
        return steps / (time.perf_counter() - t)
    env.reset(seed=seed)
    t = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            env.reset(seed=int(rng.integers(2 ** 31)))
        env.step({a: env.action_space(a).sample() for a in env.agents})
    return steps / (time.perf_counter() - t)


def part_wrapper(args) -> dict:
    env_steps(5, wrapped=True)   # warm-up: imports and the compiled kernels
    bare, wrapped = [], []
    for _ in range(args.rounds):
        bare.append(env_steps(args.steps, wrapped=False))
        wrapped.append(env_steps(args.steps, wrapped=True))
    b, w = statistics.median(bare), statistics.median(wrapped)
    print(f"1. env steps/s: bare {b:.0f}, PettingZooWrapper {w:.0f}: wrapper {b / w:.2f}x slower (target <= 2)")
    return {"bare": b, "wrapped": w, "slowdown": b / w}


def trial_times(path: Path, trials: int, start: int) -> float:
    """Seconds per training trial of the config at ``path``, trials ``start..start+trials-1``."""
    config = load_config(path, QUIET)
    algo = get_algo(config.algo.name)
    with tempfile.TemporaryDirectory() as tmp:
        shared = algo.setup(config, Path(tmp))
    env = algo.make_env(config, playing=True)
    local = algo.local(config, env, shared)
    import pickle

    if local is None:
        player, master = algo.player(config, env, shared), algo.master(config, algo.make_env(config, playing=False), shared)
    t = time.perf_counter()
    for k in range(start, start + trials):
        if local is not None:
            local.play(env, k)
        else:
            player.load(pickle.loads(pickle.dumps(algo.publish(master), protocol=5)))
            algo.apply_batch(master, [player.play(env, k)[2]])
    return (time.perf_counter() - t) / trials


def part_training(args) -> dict:
    tab, neu = [], []
    for r in range(args.rounds):
        tab.append(trial_times(TABULAR, args.trials, r * args.trials))
        neu.append(trial_times(NEURAL, args.trials, r * args.trials))
    t, n = statistics.median(tab), statistics.median(neu)
    print(f"2. training s/trial: tabular {1000 * t:.1f} ms, neural {1000 * n:.1f} ms: neural {n / t:.2f}x "
          f"(target <= 3; rounds {[f'{b / a:.2f}' for a, b in zip(tab, neu)]})")
    return {"tabular_s": t, "neural_s": n, "ratio": n / t}


def updates_per_s(inp: str, updates: int) -> float:
    from trainers.algorithms.gate.learner import Decision, Features, GateSpec
    from trainers.algorithms.gate.neural import NeuralGate

    config = load_config(NEURAL, [*QUIET, f"algo.input={inp}"])
    learner = NeuralGate(config.algo, GateSpec(agents=("a",), n_values=9, n_states=512, n_actions=5, obs_size=36))
    rng = np.random.default_rng(0)
    decisions = [Decision("a", Features(tuple(rng.random(9)), 0, rng.standard_normal(36).astype(np.float32)),
                          int(rng.integers(5)), 0.0, 0.5, False) for _ in range(4 * config.algo.replay.batch_size)]
    learner.replay.extend(learner.transitions(decisions))
    learner.update(learner.replay.sample())
    t = time.perf_counter()
    for _ in range(updates):
        learner.update(learner.replay.sample())
    return updates / (time.perf_counter() - t)


def part_updates(args) -> dict:
    out = {inp: statistics.median(updates_per_s(inp, args.updates) for _ in range(args.rounds)) for inp in ("values", "obs")}
    print(f"3. DQN updates/s on CPU (one thread): values {out['values']:.0f}, raw observation {out['obs']:.0f}")
    return out


def mas_train(trials: int, workers: int) -> float:
    """Steady trials/s of ``mas train`` in a subprocess, from outside: the parent polls ``metrics.jsonl``
    and times its growth from a quarter of the trials to nine tenths (start-up and the end excluded)."""
    with tempfile.TemporaryDirectory() as tmp:
        metrics = Path(tmp) / "run" / "metrics.jsonl"
        cmd = [sys.executable, "-m", "trainers.cli", "train", str(NEURAL), "--run-dir", f"{tmp}/run",
               "--workers", str(workers), "--checkpoint-every", "0", *sum((["--set", s] for s in [*QUIET, f"trials={trials}"]), [])]
        child = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        marks, lo, hi = {}, trials // 4, (9 * trials) // 10
        while child.poll() is None:
            n = len(metrics.read_bytes().splitlines()) if metrics.exists() else 0
            for mark in (lo, hi):
                if n >= mark and mark not in marks:
                    marks[mark] = time.perf_counter()
            time.sleep(0.05)
        assert child.returncode == 0, f"mas train exited {child.returncode}"
        assert len(metrics.read_bytes().splitlines()) == trials, "not every trial was logged once"
        return (hi - lo) / (marks[hi] - marks[lo])


def part_ray(args) -> dict:
    rates: dict[int, list[float]] = {0: [], 2: []}
    for _ in range(args.rounds):
        for w in (0, 2):
            rates[w].append(mas_train(args.ray_trials, w))
    r0, r2 = statistics.median(rates[0]), statistics.median(rates[2])
    print(f"4. mas train, steady trials/s (metrics.jsonl polled from outside): in process {r0:.1f}, 2 Ray "
          f"workers {r2:.1f}: {r2 / r0:.2f}x (target >= 1.7; rounds {[f'{b / a:.2f}' for a, b in zip(rates[0], rates[2])]})")
    return {"in_process": r0, "ray2": r2, "speedup": r2 / r0}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="interleaved repeats; medians are reported")
    ap.add_argument("--trials", type=int, default=100, help="part 2: trials per learner and round")
    ap.add_argument("--steps", type=int, default=2000, help="part 1: env steps per round")
    ap.add_argument("--updates", type=int, default=500, help="part 3: updates per round")
    ap.add_argument("--ray-trials", type=int, default=400, help="part 4: trials of the long mas train run")
    ap.add_argument("--parts", default="1,2,3,4")
    args = ap.parse_args(argv)
    parts = {"1": part_wrapper, "2": part_training, "3": part_updates, "4": part_ray}
    return {k: parts[k](args) for k in args.parts.split(",")}


if __name__ == "__main__":
    main()
