"""Command-line plumbing of distributed training, shared by ``mas train`` and ``python -m trainers.distributed``.

``add_arguments(parser)`` adds ``--workers/--address/--resume/--batch/--max-staleness/--checkpoint-every/
--max-restarts`` to a ``train`` sub-parser; ``train(args)`` runs it (config positional optional with
``--resume``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from trainers.config import ConfigError


def _nonneg_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _pos_int(text: str) -> int:
    value = int(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def add_arguments(p: argparse.ArgumentParser, *, workers: bool = True) -> None:
    if workers:
        p.add_argument("--workers", type=_nonneg_int, metavar="N",
                       help="Ray workers (0: in this process, no Ray; default: one per CPU of the Ray cluster)")
        p.add_argument("--address", metavar="ADDR", help="Ray cluster to join: auto | HOST:PORT "
                       "(default: start a local Ray with this machine's cores)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue RUN_DIR from its newest checkpoint to the "
                   "configured total (CONFIG is then read from RUN_DIR/config.yaml)")
    p.add_argument("--batch", type=_pos_int, default=8, metavar="B", help="trials per remote call (8)")
    p.add_argument("--max-staleness", type=_nonneg_int, metavar="S", help="most earlier trials a trial's "
                   "tables may lack (default: (workers - 1) * batch)")
    p.add_argument("--checkpoint-every", type=_nonneg_int, default=100, metavar="K",
                   help="trials between checkpoints (100; 0: only the final one)")
    p.add_argument("--max-restarts", type=_nonneg_int, default=3, metavar="R", help="restarts per worker (3)")


def options_from_args(args: argparse.Namespace):
    from trainers.distributed.learner import Options

    return Options(workers=args.workers, address=args.address, batch=args.batch,
                   max_staleness=args.max_staleness, checkpoint_every=args.checkpoint_every,
                   max_restarts=args.max_restarts)


def resume_config(run_dir: str | Path, overrides: list[str]):
    """The config of the run folder ``run_dir`` to resume (no ``--set``: the run continues as it began)."""
    from trainers.config import load_config
    from trainers.distributed.checkpoint import list_checkpoints

    path = Path(run_dir)
    if not (path / "config.yaml").is_file():
        raise ConfigError(f"--resume {path}: no config.yaml (not a run folder)")
    if overrides:
        raise ConfigError("--resume: --set is not allowed (the run continues with its own config.yaml)")
    if not list_checkpoints(path):
        print(f"mas train: {path} has no checkpoint; starting it from trial 0", file=sys.stderr)
    return load_config(path / "config.yaml")


def train(args: argparse.Namespace) -> int:
    from trainers import games, registry, run_dir
    from trainers.config import load_config
    from trainers.distributed import learner
    from trainers.registry import RunContext

    options = options_from_args(args)
    if args.resume:
        if args.config is not None or args.run_dir is not None:
            raise ConfigError("--resume RUN_DIR: give neither CONFIG nor --run-dir")
        config = resume_config(args.resume, args.set)
        path = Path(args.resume)
    else:
        if args.config is None:
            raise ConfigError("train: CONFIG is required (or --resume RUN_DIR)")
        config = load_config(args.config, args.set)
        entry = registry.get_algo(config.algo.name)
        if entry.check is not None:
            try:
                entry.check(config)
            except ValueError as err:
                raise ConfigError(str(err)) from err
        run_dir.check_run_dir(args.run_dir)
        games.check_game(config.game, config.seed)
        path = run_dir.make_run_dir(config, args.run_dir)
    if config.algo.name != "modular":
        raise ConfigError(f"algo.name: distributed training supports 'modular', not {config.algo.name!r}")
    print(f"mas train: run folder {path}", file=sys.stderr)
    with run_dir.MetricsLogger(path, tensorboard=config.logging.tensorboard,
                               log_every=config.logging.log_every) as logger:
        summary = learner.run(config, RunContext(path, logger, workers=args.workers, address=args.address), options)
        print(f"mas train: {logger.summary()} ({summary['mode']}, {summary['workers']} workers, "
              f"{summary['restarts']} restarts) -> {path}", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m trainers.distributed")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("train", help="train a modular config on Ray workers (or in-process: --workers 0)")
    p.add_argument("config", nargs="?", metavar="CONFIG")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--run-dir", metavar="DIR")
    add_arguments(p)
    p.set_defaults(handler=train)
    return parser


def main(argv: list[str] | None = None) -> None:
    """``python -m trainers.distributed train ...``; exits 2 with ``error: ...`` on a config/checkpoint problem."""
    args = build_parser().parse_args(argv)
    try:
        args.handler(args)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
