"""Fig. 7: how well a one-module passer learns to beat each scripted interceptor side alone.

Fig. 7 wants multi-module with schedule >= 15 points above monolithic with schedule in stage 3, where
the interceptor picks a side at random every trial. This diagnostic asks what the game allows against
each side alone: the Fig. 7 learner with one module (``configs/pass3on1_mono_schedule.yaml``) trained
for ``--trials`` trials (default 1500) against an interceptor that blocks ``right``, or ``left``, in
every trial, ``--seeds`` seeds per side (default 4) on ``--workers`` processes. It prints the success
rate per block of ``--block`` trials (default 250, a Fig. 7 stage): mean (sd) over each side's runs and
over both, then each run's last block. A passer that beats one side far more often than the Fig. 7
modules do in stage 3 shows that the gap is the learning system's (the gate, the few stage-3 trials per
side), not the physics'.

    mas study side_bounds [--trials 1500] [--seeds 4] [--block 250] [--workers 2]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from trainers.reproduce.common import outcomes, run_parallel, train_one

MONO = ROOT / "configs" / "pass3on1_mono_schedule.yaml"
SIDES = ("right", "left")


def block_rates(outs: list[str], block: int) -> list[float]:
    """The share of "success" in each block of ``block`` trials (the last one may be shorter)."""
    return [float(np.mean([o == "success" for o in outs[i:i + block]])) for i in range(0, len(outs), block)]


def side_rates(trials: int, seeds: int, block: int, workers: int) -> dict[str, list[list[float]]]:
    """Per side, per seed: ``block_rates`` of a monolithic passer trained against that side alone."""
    with tempfile.TemporaryDirectory() as tmp:
        runs = [(side, seed) for side in SIDES for seed in range(seeds)]
        jobs = [(str(MONO), [f"game.options.interceptor={side}", f"trials={trials}", "logging.tensorboard=false"],
                 seed, f"{tmp}/{side}_{seed}") for side, seed in runs]
        dirs = run_parallel(train_one, jobs, workers)
        rates = {side: [] for side in SIDES}
        for (side, _), run in zip(runs, dirs):
            rates[side].append(block_rates(outcomes(run), block))
    return rates


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1500, help="trials per run (1500)")
    parser.add_argument("--seeds", type=int, default=4, help="seeds per side (4)")
    parser.add_argument("--block", type=int, default=250, help="trials per block (250: a Fig. 7 stage)")
    parser.add_argument("--workers", type=int, default=2, help="processes (2)")
    args = parser.parse_args(argv)
    if min(args.trials, args.seeds, args.block, args.workers) < 1:
        parser.error("--trials, --seeds, --block and --workers must be >= 1")
    rates = side_rates(args.trials, args.seeds, args.block, args.workers)
    blocks = [f"{i + 1}-{min(i + args.block, args.trials)}" for i in range(0, args.trials, args.block)]
    print(f"the monolithic Fig. 7 passer against one fixed side, {args.seeds} seeds per side: success % per block "
          "of trials, mean (sd)")
    print(f"  {'side':6s} " + " ".join(f"{b:>13s}" for b in blocks))
    for label, runs in (*((side, rates[side]) for side in SIDES), ("both", rates["right"] + rates["left"])):
        table = 100 * np.array(runs)
        print(f"  {label:6s} " + " ".join(f"{m:6.1f} ({s:4.1f})" for m, s in zip(table.mean(0), table.std(0))))
    print("  each run's last block: " + ", ".join(f"{side} {seed}: {100 * runs[-1]:.1f} %"
                                                for side in SIDES for seed, runs in enumerate(rates[side])))


if __name__ == "__main__":
    main()
