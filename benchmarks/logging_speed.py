"""Logging speed: wall time of `mas train` with the default logging against `--set logging.tensorboard=false`.

What a user sees, from outside: each run is the user's own command in a subprocess,

    mas train configs/offense5on4.yaml --workers 0 --set trials=N
    mas train configs/pass3on1_multi_schedule.yaml --workers 0

once with the config's logging (TensorBoard on, ``log_every: 1``, the gate's episode images) and once
with ``logging.tensorboard=false`` (``metrics.jsonl`` only), the two interleaved over the repeats (the
order alternates, so a drift of the machine's load falls on both alike). Each pair of runs gives the
logging share ``(t_default - t_off) / t_default`` and the ratio ``t_default / t_off``; the medians over
the repeats are printed, of the wall time (the target's) and of the CPU time (user + system, all threads:
less sensitive to the load of a shared machine, and it counts work moved to other threads). The runs go to
a temporary ``logging.root``; the gate's behaviour modules are pretrained into (or loaded from) the
config's cache as ``mas train`` does, by an untimed first run.
With ``--baseline DIR`` (another checkout, e.g. an earlier revision) its code is timed the same way in the
same interleaved loop (from this checkout's folder: the same configs and cache), and the ratio of the two
``t_default`` is printed too. Target: a logging share <= 10 % at the defaults.

    python benchmarks/logging_speed.py [--trials 4000] [--pass-trials 750] [--repeats 3] [--only offense5on4]
                                       [--baseline DIR]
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


def launcher(checkout: Path | None) -> list[str]:
    """The ``mas`` entry point of this interpreter's environment (else the module it runs); for a baseline
    checkout, the same call of ``trainers.cli.main`` with that checkout's packages first on the path."""
    if checkout is not None:
        return [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(checkout)!r}); "
                                      "from trainers.cli import main; sys.exit(main())"]
    script = Path(sys.executable).with_name("mas")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "trainers.cli"]


def train(checkout: Path | None, config: str, trials: int | None, extra: list[str], root: Path) -> tuple[float, float]:
    """Wall and CPU (user + system, all its threads) seconds of one ``mas train`` run (its run folder under
    ``root``, removed after), run in this checkout (its configs and pretrain cache) with ``checkout``'s code."""
    runs = Path(tempfile.mkdtemp(dir=root))
    cmd = [*launcher(checkout), "train", config, "--workers", "0",
           *(["--set", f"trials={trials}"] if trials else []), "--set", f"logging.root={runs}", *extra]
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


def measure(name: str, trials: int | None, repeats: int, root: Path, baseline: Path | None) -> None:
    config = CASES[name]
    codes = {"this": None, **({"baseline": baseline} if baseline else {})}
    order = [(code, variant) for code in codes for variant in VARIANTS]
    for checkout in codes.values():  # untimed: pretrains the gate's modules (cached), compiles, warms caches
        train(checkout, config, 1, [], root)
    runs: dict[tuple[str, str], list[tuple[float, float]]] = {key: [] for key in order}
    for r in range(repeats):
        for code, variant in (order if r % 2 == 0 else order[::-1]):
            runs[code, variant].append(train(codes[code], config, trials, VARIANTS[variant], root))
    shown = f"trials={trials}" if trials else "its trials"
    print(f"{name} ({config}, {shown}, --workers 0), {repeats} interleaved repeats:")
    for code in codes:
        if baseline:
            print(f" {code}: {ROOT if code == 'this' else baseline}")
        for k, clock in enumerate(("wall", "cpu")):
            default, off = ([run[k] for run in runs[code, v]] for v in VARIANTS)
            shares = [(d - o) / d for d, o in zip(default, off)]
            print(f"  {clock}: t_default median {statistics.median(default):7.2f} s (runs {_row(default, '.2f')}), "
                  f"t_off {statistics.median(off):7.2f} s (runs {_row(off, '.2f')})")
            print(f"  {clock}: logging share (t_default - t_off) / t_default median {statistics.median(shares):6.1%} "
                  f"(runs {_row(shares, '.1%')}), ratio t_default / t_off median "
                  f"{statistics.median(d / o for d, o in zip(default, off)):.3f}")
    if baseline:
        for k, clock in enumerate(("wall", "cpu")):
            ratios = [t[k] / b[k] for t, b in zip(runs["this", "default"], runs["baseline", "default"])]
            print(f"  {clock}: t_default this / baseline median {statistics.median(ratios):.3f} "
                  f"(runs {_row(ratios, '.3f')})")


def _row(values, spec: str) -> str:
    return " ".join(format(v, spec) for v in values)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4000, help="trials of the 5-on-4 gate run")
    ap.add_argument("--pass-trials", type=int, default=None,
                    help="trials of the 3-on-1 run (default: the config's)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", choices=sorted(CASES), help="one of the two runs")
    ap.add_argument("--baseline", type=Path, metavar="DIR",
                    help="another checkout (e.g. `git archive REV | tar -x -C DIR`) whose code is timed the same "
                         "way, interleaved with this one's")
    args = ap.parse_args(argv)
    trials = {"offense5on4": args.trials, "pass3on1_multi_schedule": args.pass_trials}
    with tempfile.TemporaryDirectory(prefix="logging_speed-") as root:
        for name in CASES:
            if args.only in (None, name):
                measure(name, trials[name], args.repeats, Path(root), args.baseline)


if __name__ == "__main__":
    main()
