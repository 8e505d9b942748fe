"""The ``mas`` command: ``train``, ``eval``, ``reproduce``, ``compare``, ``pretrain``, ``watch``, ``bench``,
``study``.

``main(argv)`` returns on success and raises ``SystemExit(code)`` otherwise. A config problem (unknown
or ill-typed key, bad game option, unusable ``--run-dir``) prints ``error: <message naming the key>``
to stderr and exits 2 before any run folder is made; a run that cannot go on (``RunError``: its Ray
workers are lost) prints ``error: <why and how to resume>`` and exits 1.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable

from trainers.argtypes import positive_int
from trainers.errors import ConfigError, RunError

Handler = Callable[[argparse.Namespace], int]


def cmd_train(args: argparse.Namespace) -> int:
    from pathlib import Path

    import json

    from trainers import games, registry, run_dir
    from trainers.config import load_config
    from trainers.distributed import checkpoint, cli as distributed
    from trainers.summary import closing_line

    if args.resume is not None:  # continue a run folder from its newest checkpoint
        config, path = distributed.resume_config(args), Path(args.resume)
        if checkpoint.is_complete(path, config.trials):
            print(f"mas train: {path} is already complete ({config.trials} trials); nothing to do", file=sys.stderr)
            return 0
        algorithm = registry.get_algo(config.algo.name)
    else:
        if args.config is None:
            raise ConfigError("train: CONFIG is required (or --resume RUN_DIR)")
        config = load_config(args.config, args.set)
        algorithm = registry.get_algo(config.algo.name)
        algorithm.check(config)
        run_dir.check_run_dir(args.run_dir)
        games.check_game(config.game, config.seed)
        path = run_dir.make_run_dir(config, args.run_dir)
    print(f"mas train: run folder {path}", file=sys.stderr)
    options, on_ray = distributed.placement(algorithm, args, path)

    def train(attempt: int) -> int:
        with distributed.prepare(options, on_ray) as prepared:  # Ray starts now, beside the logger's imports
            with run_dir.MetricsLogger(path, tensorboard=config.logging.tensorboard,
                                       log_every=config.logging.log_every) as logger:
                distributed.run(algorithm, config, run_dir.RunContext(path, logger), prepared)
                run_dir.log_final(logger, config)
        outcomes = [json.loads(line)["outcome"] for line in (path / "metrics.jsonl").read_text().splitlines()]
        print(f"mas train: {closing_line(config, outcomes)} -> {path}", file=sys.stderr)
        return 0

    if on_ray and getattr(args, "supervise", False):  # the command: Ray may take the driver's process down
        from trainers.distributed.supervise import supervised

        return supervised(lambda attempt: reported(train, attempt), attempts=options.max_restarts, run_dir=path,
                          joined=bool(options.address))
    return train(0)


def cmd_watch(args: argparse.Namespace) -> int:
    from trainers.watch import strip, watch

    if args.strip:
        strip(args.target, args.strip, seed=args.seed, every=args.every)
    else:
        watch(args.target, args.out, episodes=args.episodes, seed=args.seed, every=args.every)
    return 0


def _scripts(folder, command: str) -> dict[str, str]:
    """The scripts of ``folder`` (a module named ``_...`` is a script's helper), each with its docstring's
    first line, read without importing it."""
    import ast

    if not folder.is_dir():
        raise ConfigError(f"{command}: no {folder.name}/ folder beside the package ({folder}); run from a checkout")
    out = {}
    for path in sorted(folder.glob("*.py")):
        if not path.stem.startswith("_"):
            doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
            out[path.stem] = doc.strip().splitlines()[0] if doc.strip() else ""
    return out


def _pick(scripts: dict[str, str], name: str | None, command: str, kind: str) -> bool:
    """List ``scripts`` when no ``name`` is given (False), refuse an unknown one, True to run it."""
    if name is None:
        width = max(map(len, scripts), default=0)
        print("\n".join(f"{n:{width}s}  {line}" for n, line in scripts.items()))
        return False
    if name not in scripts:
        raise ConfigError(f"{command}: unknown {kind} {name!r}; available: {', '.join(scripts)}")
    return True


def cmd_bench(args: argparse.Namespace) -> int:
    import runpy
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "benchmarks"
    if not _pick(_scripts(folder, "bench"), args.name, "bench", "benchmark"):
        return 0
    saved = sys.argv
    sys.argv = [str(folder / f"{args.name}.py"), *args.args]
    try:
        runpy.run_path(sys.argv[0], run_name="__main__")
    finally:
        sys.argv = saved
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    import importlib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    if not _pick(_scripts(root / "studies", "study"), args.name, "study", "study"):
        return 0
    if str(root) not in sys.path:   # studies/ is a package of the checkout, not of the installed project
        sys.path.insert(0, str(root))
    # imported under its own name, not run as __main__, so that its functions reach spawned processes
    study = importlib.import_module(f"studies.{args.name}")
    saved = sys.argv
    sys.argv = [f"mas study {args.name}", *args.args]
    try:
        study.main(args.args)
    finally:
        sys.argv = saved
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from trainers import evaluate

    result = evaluate.evaluate_run(args.run_dir, trials=args.trials, epsilon=args.epsilon,
                                   restrict=evaluate.parse_restrict(args.restrict), seed=args.seed)
    for line in evaluate.report_lines(result):
        print(line)
    print(evaluate.rates_json(result), flush=True)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from trainers.reproduce import reproduce

    reproduce(args.name, args.out, seeds=args.seeds, workers=args.workers, overrides=args.set,
              eval_trials=args.eval_trials, address=args.address, game_version=args.game_version,
              raw_factor=args.raw_factor)
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from trainers.calibrate import calibrate

    calibrate(args.game, args.out, grid=args.grid, workers=args.workers, address=args.address)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from trainers.reproduce.compare import compare

    result = compare(args.run_dirs, args.out, eval_trials=args.eval_trials, window=args.window, workers=args.workers)
    print(f"mas compare: {len(result['groups'])} group(s) of {len(args.run_dirs)} run(s) -> {args.out}", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mas", description="Modular multi-agent RL for RoboCup MSL games: train, "
                                     "evaluate, reproduce the paper's figures, watch, benchmark. "
                                     "`mas COMMAND --help` documents each command.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("train", help="run an experiment config, in process or on Ray workers", description=(
        "Train CONFIG's algorithm for its trials into a run folder (config.yaml, metrics.jsonl, TensorBoard "
        "events, tables.mas, checkpoints/). A learning algorithm plays on an embedded local Ray, one worker "
        "per core, unless --workers 0 (in this process) or --address (a cluster). A bad config or flag "
        "prints 'error: ...' and exits 2 before any run folder is made."))
    p.add_argument("config", metavar="CONFIG", nargs="?",
                   help="experiment YAML, e.g. configs/pass3on1_random.yaml (omitted with --resume)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key (dotted path; value parsed as YAML); repeatable")
    p.add_argument("--run-dir", metavar="DIR", help="run folder (default: <logging.root>/<game>__<experiment>__<seed>__<time>)")
    from trainers.distributed.cli import add_arguments as add_placement

    add_placement(p)  # --workers --address --resume --batch --max-staleness --checkpoint-every --max-restarts
    p.set_defaults(handler=cmd_train)

    p = sub.add_parser("eval", help="evaluate a finished run (no learning); last stdout line: JSON rates", description=(
        "Play evaluation trials of a finished run with learning off (its tables, the gate running). The lines "
        "before the last show, per learning agent, which module it selected against the opponent's policy; "
        'the last stdout line is {"success": .., "failure": .., "draw": .., "trials": N}. --restrict '
        "passer_0=0 lets an agent choose only those modules (Table 1's LM0 / LM1 rows); --epsilon 1 is 100 % "
        "random. An unknown agent or module exits 2."))
    p.add_argument("run_dir", metavar="RUN_DIR", help="a finished run folder (mas train's)")
    p.add_argument("--trials", type=positive_int, default=500, metavar="N", help="evaluation trials (500)")
    p.add_argument("--epsilon", type=float, default=0.0, metavar="E", help="random-action rate (0)")
    p.add_argument("--restrict", action="append", default=[], metavar="AGENT=ID[,ID...]",
                   help="let AGENT's gate choose only these modules, e.g. passer_0=0; repeatable")
    p.add_argument("--seed", type=int, metavar="S", help="evaluation seed (default: the run's seed)")
    p.set_defaults(handler=cmd_eval)

    p = sub.add_parser("reproduce", help="reproduce one of the paper's figures or tables "
                       "(fig7 | table1 | fig13 | fig15), the tabular gate against the neural gate (neural), the "
                       "worker-count invariance of training (workers), or all of the paper in one report (all)",
                       description=(
        "Run one of the paper's experiments for K seeds in parallel processes and write into DIR results.json, "
        "PNG plots and a markdown table with the paper's numbers beside ours, plus ordinary run folders "
        "(usable with mas eval). fig7: the four 3-on-1 learning curves and the stage-3 module choice against "
        "the interceptor's side; table1: the 1-vs-1 duel and its five rows; fig13 / fig15: the 5-on-4 gate "
        "with / without the receivers' estimators; neural: the tabular gate, the neural gate on the 9 values "
        "and on the raw observation, and the ratio of their trials to the same success; workers: the Fig. 7 learner on 0, 1, 2 and 4 workers "
        "against the in-process run; all: every experiment at once on Ray, one report (DIR/report.md, "
        "DIR/results.json). Re-running reuses finished runs."))
    p.add_argument("name", metavar="NAME", choices=["all", "fig7", "table1", "fig13", "fig15", "neural", "workers"],
                   help="all (every experiment, one report) | fig7 | table1 | fig13 | fig15 | neural | workers")
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the results and the run folders")
    p.add_argument("--seeds", type=positive_int, default=3, metavar="K", help="seeds per config (3)")
    p.add_argument("--workers", type=positive_int, metavar="N", help="processes (default: os.cpu_count())")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of every config run (e.g. trials=60 for a quick check)")
    p.add_argument("--eval-trials", type=positive_int, default=500, metavar="N",
                   help="table1: evaluation trials per row and seed; fig13, fig15, neural: per run (500)")
    p.add_argument("--address", metavar="ADDR", help="all: the Ray cluster to run on (default: an embedded local "
                   "Ray with --workers CPUs)")
    p.add_argument("--game-version", type=int, choices=(0, 1), metavar="N", help="play version N of the games "
                   "(default: the configs' own)")
    p.add_argument("--raw-factor", type=positive_int, metavar="F",
                   help="neural, all: the raw-observation learner's trials, F times the tabular gate's (neural: 10; "
                   "all: 1, so that the whole report fits 15 minutes on 2 cores)")
    p.set_defaults(handler=cmd_reproduce)

    p = sub.add_parser("calibrate", help="choose a v1 game's free parameters by the protocol of docs/calibration.md",
                       description=(
        "Sweep GAME's v1 parameters with Ray Tune (a coarse grid, then a finer star around its best), choose the "
        "point nearest the fit target, then run the held-out checks on it and on v0. Writes DIR/calibration.md "
        "and DIR/calibration.json; running it again with the same DIR resumes."))
    p.add_argument("game", metavar="GAME", choices=["offense5on4", "pass3on1"], help="offense5on4 | pass3on1")
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the table, the Tune experiments and the runs")
    p.add_argument("--workers", type=positive_int, metavar="N", help="CPUs of the embedded Ray (default: all)")
    p.add_argument("--address", metavar="ADDR", help="a Ray cluster to run on instead")
    p.add_argument("--grid", choices=["default", "tiny"], default="default",
                   help="default (the protocol's), or tiny (2 points, small budgets: a check of the machinery)")
    p.set_defaults(handler=cmd_calibrate)

    p = sub.add_parser("compare", help="success curves of several runs on the same axes, and a table (PNG, md, JSON)")
    p.add_argument("run_dirs", metavar="RUN_DIR", nargs="+")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--eval-trials", type=positive_int, default=500, metavar="N",
                   help="greedy evaluation trials per run, as mas eval (500)")
    p.add_argument("--window", type=positive_int, default=100, metavar="W", help="trials of the success curve (100)")
    p.add_argument("--workers", type=positive_int, metavar="N", help="evaluation processes (default: os.cpu_count())")
    p.set_defaults(handler=cmd_compare)

    from trainers.pretrain import add_parser as add_pretrain

    add_pretrain(sub)

    p = sub.add_parser("watch", help="render episodes of a run or a config to a GIF", description=(
        "Write a GIF of a run's learned policy (greedy, learning off) or of random play of a config's game."))
    p.add_argument("target", metavar="RUN_DIR|CONFIG", help="a run folder (its policy) or a config (random play)")
    p.add_argument("--out", metavar="FILE.gif", help="default: RUN_DIR/watch.gif, or <game>__<experiment>.gif")
    p.add_argument("--episodes", type=positive_int, default=1, metavar="N", help="episodes (1)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the episodes (0)")
    p.add_argument("--every", type=positive_int, default=2, metavar="K", help="draw every K-th physics frame")
    p.add_argument("--strip", metavar="FILE.png", help="instead of a GIF: twelve labelled top views of one greedy "
                   "episode (the paper's Fig. 14)")
    p.set_defaults(handler=cmd_watch)

    p = sub.add_parser("bench", help="list or run the speed benchmarks in benchmarks/ (e.g. env_speed)", description=(
        "Without NAME, list the speed benchmarks of benchmarks/ with the first line of each docstring; with "
        "NAME, run it with ARGS (NAME --help: its own options). Each prints ratios against a baseline "
        "measured in the same run. Needs a checkout."))
    p.add_argument("name", nargs="?", metavar="NAME", help="benchmark script name; omit to list them")
    p.add_argument("args", nargs=argparse.REMAINDER, help="arguments passed to the benchmark")
    p.set_defaults(handler=cmd_bench)

    p = sub.add_parser("study", help="list or run the investigations in studies/ that back the docs' claims "
                       "(e.g. gate_oracle)", description=(
        "Without NAME, list the studies of studies/ with the first line of each docstring; with NAME, run it "
        "with ARGS (NAME --help: its own options). docs/studies.md says what each asks and found. Needs a "
        "checkout."))
    p.add_argument("name", nargs="?", metavar="NAME", help="study name; omit to list them")
    p.add_argument("args", nargs=argparse.REMAINDER, help="arguments passed to the study (NAME --help: its own)")
    p.set_defaults(handler=cmd_study)
    return parser


def reported(handler: Callable, *args) -> int:
    """``handler(*args)``'s exit status, a user's mistake or a run that cannot go on as its one line."""
    try:
        return handler(*args)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except RunError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("mas: interrupted", file=sys.stderr)
        return 130


def main(argv: list[str] | None = None) -> None:
    """``mas ARGV``; as the command itself (``argv`` None), a Ray run's driver is supervised
    (:mod:`trainers.distributed.supervise`)."""
    args = build_parser().parse_args(argv)
    args.supervise = argv is None
    code = reported(args.handler, args)
    if code:
        raise SystemExit(code)


if __name__ == "__main__":
    main()
