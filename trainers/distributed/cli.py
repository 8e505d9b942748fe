"""``mas train`` plumbing of the runner: the placement flags and ``--resume``.

``add_arguments(parser)`` adds ``--workers/--address/--resume/--batch/--max-staleness/--checkpoint-every/
--max-restarts/--dashboard`` to the ``train`` sub-parser. With no flag a run goes where its algorithm
says (``default_workers``: an embedded local Ray with one worker per core of this machine, or in this
process for one that learns nothing); ``--workers 0`` keeps it in this process without Ray (checkpoints
and ``--resume`` included); ``--address`` joins a cluster.

:func:`placement` works out the run's options; :func:`prepare` starts (or joins) Ray in the background
when the run uses it, so that Ray's start overlaps the driver's own (TensorBoard's import, the
algorithm's setup); :func:`run` trains.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from pathlib import Path

from trainers.argtypes import nonneg_int, positive_int
from trainers.distributed.checkpoint import latest_checkpoint, list_checkpoints
from trainers.distributed.driver import train
from trainers.distributed.options import Options
from trainers.errors import ConfigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=nonneg_int, metavar="N",
                   help="Ray workers (default: one per core of the embedded local Ray, or per cluster CPU with "
                   "--address; 0: in this process, no Ray)")
    p.add_argument("--address", metavar="ADDR", help="Ray cluster to join: auto | HOST:PORT "
                   "(default: start an embedded local Ray with this machine's cores)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue RUN_DIR from its newest checkpoint to the "
                   "configured total (its config.yaml; give no CONFIG)")
    p.add_argument("--batch", type=positive_int, metavar="B", help="trials per remote call (default: 8 on "
                   "1-2 workers, 1 from 3 on; with --max-staleness S: the largest up to 8 that keeps all busy)")
    p.add_argument("--max-staleness", type=nonneg_int, metavar="S", help="most earlier trials a trial's "
                   "tables may lack (default: the least that keeps every worker busy)")
    p.add_argument("--checkpoint-every", type=nonneg_int, metavar="K",
                   help="trials between checkpoints (default 100 per worker, 100 with --workers 0; 0: only the "
                        "final one)")
    p.add_argument("--max-restarts", type=nonneg_int, metavar="R",
                   help="restarts of a dead Ray worker, and of the embedded Ray after its node died, before the "
                        "run stops (3)")
    p.add_argument("--dashboard", action="store_true", default=None,
                   help="start the embedded Ray with its dashboard (http://127.0.0.1:8265; needs ray[default]); "
                        "off by default: the dashboard's processes cost a short run's cores")


def options_from_args(args: argparse.Namespace, saved: dict | None = None) -> Options:
    """Options from the flags; a flag not given takes the resumed checkpoint's value (``saved``), else
    the default. So ``mas train --resume RUN_DIR`` continues with the run's own workers, batch, ..."""
    saved = saved or {}
    given = {"workers": args.workers, "address": args.address, "batch": args.batch,
             "max_staleness": args.max_staleness, "checkpoint_every": args.checkpoint_every,
             "max_restarts": args.max_restarts, "dashboard": args.dashboard}
    names = {f.name for f in fields(Options)}
    values = {k: v for k, v in saved.items() if k in names}
    values.update({k: v for k, v in given.items() if v is not None})
    return Options(**values)


def resume_config(args: argparse.Namespace):
    """The config of the run folder to resume (no CONFIG, --run-dir or --set: it continues as it began)."""
    from trainers.config import load_config

    path = Path(args.resume)
    if args.config is not None or args.run_dir is not None or args.set:
        raise ConfigError("--resume RUN_DIR: give no CONFIG, --run-dir or --set (the run keeps its config.yaml)")
    if not (path / "config.yaml").is_file():
        raise ConfigError(f"--resume {path}: no config.yaml (not a run folder)")
    config = load_config(path / "config.yaml")
    if not list_checkpoints(path):
        print(f"mas train: {path} has no checkpoint; starting it again from trial 0", file=sys.stderr)
    return config


class Prepared:
    """A run's options and the Ray being started for it (None: the run stays in this process)."""

    def __init__(self, options: Options, starting=None):
        self.options, self.starting = options, starting

    def __enter__(self) -> Prepared:
        return self

    def __exit__(self, *exc) -> None:
        if self.starting is not None:  # the run never got to take it over (it failed before)
            self.starting.close()
            self.starting = None


def placement(algorithm, args: argparse.Namespace, run_dir: Path) -> tuple[Options, bool]:
    """The run's options (a resumed run's own, but for the flags given) and whether it plays on Ray."""
    state = latest_checkpoint(run_dir) if args.resume is not None else None
    options = options_from_args(args, state["options"] if state else None)
    workers = options.workers if options.workers is not None else algorithm.default_workers
    return options, workers != 0


def prepare(options: Options, on_ray: bool) -> Prepared:
    """Ray started (or joined) in the background when the run plays on it."""
    if not on_ray:
        return Prepared(options)
    from trainers.distributed.ray_pool import start_in_background

    return Prepared(options, start_in_background(options))


def run(algorithm, config, ctx, prepared: Prepared) -> dict:
    starting, prepared.starting = prepared.starting, None   # the run owns it now (and shuts it down)
    summary = train(algorithm, config, ctx, prepared.options, starting=starting)
    restarts = f", {summary['restarts']} worker restarts" if summary["mode"] == "ray" else ""
    if summary.get("ray_restarts"):
        restarts += f", the embedded Ray started again {summary['ray_restarts']} times"
    print(f"mas train: {summary['mode']}, {summary['workers']} workers{restarts}", file=sys.stderr)
    return summary
