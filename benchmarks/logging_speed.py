"""Logging speed: wall time of `mas train` with the default logging against `--set logging.tensorboard=false`.

What a user sees, from outside: each run is the user's own command in a subprocess,

    mas train configs/offense5on4.yaml --workers 0 --set trials=N
    mas train configs/pass3on1_multi_schedule.yaml --workers 0

once with the config's logging (TensorBoard on, ``log_every: 1``, the gate's episode images) and once
with ``logging.tensorboard=false`` (``metrics.jsonl`` only), the two interleaved over the repeats (the
order alternates, so a drift of the machine's load falls on both alike). Each pair of runs gives the
logging share ``(t_default - t_off) / t_default`` and the ratio ``t_default / t_off``; the medians over
the repeats are printed, of the wall time (the target's) and of the CPU time (user + system, all threads:
less sensitive to the load of a shared machine, and it counts work moved to other threads). The runs go to a temporary ``logging.root``; the gate's behaviour modules are
pretrained into (or loaded from) the config's cache as ``mas train`` does, by an untimed first run.
Target: a logging share <= 10 % at the defaults.

    python benchmarks/logging_speed.py [--trials 4000] [--pass-trials 750] [--repeats 3] [--only offense5on4]
"""

from __future__ import annotations

import argparse
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {"offense5on4": "configs/offense5on4.yaml", "pass3on1_multi_schedule": "configs/pass3on1_multi_schedule.yaml"}
VARIANTS = {"default": [], "off": ["--set", "logging.tensorboard=false"]}


def mas_command() -> list[str]:
    """The ``mas`` entry point of this interpreter's environment (else the module it runs)."""
    script = Path(sys.executable).with_name("mas")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "trainers.cli"]


def train(config: str, trials: int | None, extra: list[str], root: Path) -> tuple[float, float]:
    """Wall and CPU (user + system, all its threads) seconds of one ``mas train`` run (its run folder under
    ``root``, removed after)."""
    runs = Path(tempfile.mkdtemp(dir=root))
    cmd = [*mas_command(), "train", config, "--workers", "0", *(["--set", f"trials={trials}"] if trials else []),
           "--set", f"logging.root={runs}", *extra]
    cpu = _children_cpu()
    t = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr[-2000:]}")
    shutil.rmtree(runs)
    return wall, _children_cpu() - cpu


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measure(name: str, trials: int | None, repeats: int, root: Path) -> None:
    config = CASES[name]
    train(config, 1, [], root)  # untimed: pretrains the gate's modules (cached), warms the disk cache
    runs: dict[str, list[tuple[float, float]]] = {v: [] for v in VARIANTS}
    for r in range(repeats):
        for variant in (list(VARIANTS) if r % 2 == 0 else list(reversed(VARIANTS))):
            runs[variant].append(train(config, trials, VARIANTS[variant], root))
    shown = f"trials={trials}" if trials else "its trials"
    print(f"{name} ({config}, {shown}, --workers 0), {repeats} interleaved repeats:")
    for k, clock in enumerate(("wall", "cpu")):
        default, off = ([run[k] for run in runs[v]] for v in VARIANTS)
        shares = [(d - o) / d for d, o in zip(default, off)]
        print(f"  {clock}: t_default median {statistics.median(default):7.2f} s (runs {_row(default, '.2f')}), "
              f"t_off {statistics.median(off):7.2f} s (runs {_row(off, '.2f')})")
        print(f"  {clock}: logging share (t_default - t_off) / t_default median {statistics.median(shares):6.1%} "
              f"(runs {_row(shares, '.1%')}), ratio t_default / t_off median "
              f"{statistics.median(d / o for d, o in zip(default, off)):.3f}")


def _row(values, spec: str) -> str:
    return " ".join(format(v, spec) for v in values)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4000, help="trials of the 5-on-4 gate run")
    ap.add_argument("--pass-trials", type=int, default=None,
                    help="trials of the 3-on-1 run (default: the config's)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", choices=sorted(CASES), help="one of the two runs")
    args = ap.parse_args(argv)
    trials = {"offense5on4": args.trials, "pass3on1_multi_schedule": args.pass_trials}
    with tempfile.TemporaryDirectory(prefix="logging_speed-") as root:
        for name in CASES:
            if args.only in (None, name):
                measure(name, trials[name], args.repeats, Path(root))


if __name__ == "__main__":
    main()
