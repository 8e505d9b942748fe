"""``mas train`` plumbing of distributed training: the flags, which runs go to the distributed runner,
and ``--resume``.

``add_arguments(parser)`` adds ``--workers/--address/--resume/--batch/--max-staleness/--checkpoint-every/
--max-restarts`` to the ``train`` sub-parser. Every run of an algorithm in ``DISTRIBUTED_ALGOS`` goes to
:func:`trainers.distributed.learner.run`: with no flag it starts an embedded local Ray with one worker
per core of this machine; ``--workers 0`` keeps it in this process without Ray (checkpoints and
``--resume`` included); ``--address`` joins a cluster. An algorithm outside that list (``random``: it
learns nothing, so there is nothing to circulate) runs its own single-process ``run`` and refuses the
Ray flags. ``mas reproduce`` calls the algorithms' single-process ``run`` directly, one run per process.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from trainers.config import ConfigError

DISTRIBUTED_ALGOS = ("modular", "gate")  # algorithms with a registered distributed Program


def _nonneg_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    from trainers.cli import positive_int  # one definition of the flag types; cli.py is loaded by now

    p.add_argument("--workers", type=_nonneg_int, metavar="N",
                   help="Ray workers (default: one per core of the embedded local Ray, or per cluster CPU with "
                   "--address; 0: in this process, no Ray)")
    p.add_argument("--address", metavar="ADDR", help="Ray cluster to join: auto | HOST:PORT "
                   "(default: start an embedded local Ray with this machine's cores)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue RUN_DIR from its newest checkpoint to the "
                   "configured total (its config.yaml; give no CONFIG)")
    p.add_argument("--batch", type=positive_int, metavar="B", help="trials per remote call (default: 8 on "
                   "1-2 workers, 1 from 3 on; with --max-staleness S: the largest up to 8 that keeps all busy)")
    p.add_argument("--max-staleness", type=_nonneg_int, metavar="S", help="most earlier trials a trial's "
                   "tables may lack (default: (workers - 1) * B; B = 8 on 1-2 workers, 1 from 3 on)")
    p.add_argument("--checkpoint-every", type=_nonneg_int, metavar="K",
                   help="trials between checkpoints (default 100 per worker, 100 with --workers 0; 0: only the "
                        "final one)")
    p.add_argument("--max-restarts", type=_nonneg_int, metavar="R",
                   help="restarts of a dead Ray worker before the run fails (3)")


def options_from_args(args: argparse.Namespace, saved: dict | None = None):
    """Options from the flags; a flag not given takes the resumed checkpoint's value (``saved``), else
    the default. So ``mas train --resume RUN_DIR`` continues with the run's own workers, batch, ..."""
    from dataclasses import fields

    from trainers.distributed.learner import Options

    saved = saved or {}
    given = {"workers": args.workers, "address": args.address, "batch": args.batch,
             "max_staleness": args.max_staleness, "checkpoint_every": args.checkpoint_every,
             "max_restarts": args.max_restarts}
    names = {f.name for f in fields(Options)}
    values = {k: v for k, v in saved.items() if k in names}
    values.update({k: v for k, v in given.items() if v is not None})
    return Options(**values)


def resume_config(args: argparse.Namespace):
    """The config of the run folder to resume (no CONFIG, --run-dir or --set: it continues as it began)."""
    from trainers.config import load_config
    from trainers.distributed.checkpoint import list_checkpoints

    path = Path(args.resume)
    if args.config is not None or args.run_dir is not None or args.set:
        raise ConfigError("--resume RUN_DIR: give no CONFIG, --run-dir or --set (the run keeps its config.yaml)")
    if not (path / "config.yaml").is_file():
        raise ConfigError(f"--resume {path}: no config.yaml (not a run folder)")
    config = load_config(path / "config.yaml")
    if config.algo.name not in DISTRIBUTED_ALGOS:
        raise ConfigError(f"--resume: algo.name {config.algo.name!r} has no checkpoints "
                          f"(supported: {', '.join(DISTRIBUTED_ALGOS)})")
    if not list_checkpoints(path):
        print(f"mas train: {path} has no checkpoint; starting it again from trial 0", file=sys.stderr)
    return config


def check_supported(config, args: argparse.Namespace) -> None:
    """Refuse Ray flags for an algorithm that only runs in one process (rather than ignore them)."""
    from trainers.config import ConfigError

    wants_ray = (args.workers or 0) > 0 or args.address is not None
    if wants_ray and config.algo.name not in DISTRIBUTED_ALGOS:
        raise ConfigError(f"--workers/--address: algorithm {config.algo.name!r} runs in one process only "
                          f"(on Ray: {', '.join(sorted(DISTRIBUTED_ALGOS))}); use --workers 0 or drop the flag")


def handles(config, args: argparse.Namespace) -> bool:
    """Whether ``mas train`` gives this run to the distributed runner (Ray by default, see the module doc)."""
    return config.algo.name in DISTRIBUTED_ALGOS


def run(config, ctx, args: argparse.Namespace) -> dict:
    from trainers.distributed.checkpoint import latest_checkpoint
    from trainers.distributed.learner import run as run_distributed

    state = latest_checkpoint(ctx.run_dir) if args.resume is not None else None
    summary = run_distributed(config, ctx, options_from_args(args, state["options"] if state else None))
    print(f"mas train: {summary['mode']}, {summary['workers']} workers, {summary['restarts']} worker restarts",
          file=sys.stderr)
    return summary
