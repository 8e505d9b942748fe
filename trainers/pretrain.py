"""``mas pretrain CONFIG [--set KEY=VALUE]``: train (or find cached) the a-priori behaviour modules of a gate run.

Also runnable as ``python -m trainers.pretrain CONFIG``. The procedure is documented in
:mod:`trainers.algorithms.gate.behaviours`; the artifact lands at ``<algo.pretrain.cache>/behaviours-<hash>.mas``
and ``mas train`` of the same config loads it instead of pretraining again. Prints the path (last
line) and the pretrain statistics as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys

from trainers.errors import ConfigError


def pretrain(config_path: str, overrides: list[str] | None = None) -> str:
    from trainers.algorithms.gate.behaviours import load_or_pretrain
    from trainers.algorithms.gate.config import GateConfig
    from trainers.config import load_config

    config = load_config(config_path, overrides or [])
    if not isinstance(config.algo, GateConfig):
        raise ConfigError(f"algo.name: pretrain needs a gate config, got {config.algo.name!r}")
    snap, path, trained = load_or_pretrain(config, progress=True, log=lambda m: print(m, file=sys.stderr))
    print(json.dumps({"trained": trained, "stats": snap.get("stats", {})}))
    print(path)
    return str(path)


def add_parser(sub) -> None:
    """The ``pretrain`` subcommand for ``trainers.cli``."""
    p = sub.add_parser("pretrain", help="pretrain (or find cached) the behaviour modules of a gate config",
                       description="Train, or find in algo.pretrain.cache, the 5-on-4 behaviour modules (the "
                       "lower layer) that CONFIG's gate uses; mas train of a gate config does this itself when "
                       "needed. Prints the pretrain statistics as JSON, then the artifact's path.")
    p.add_argument("config", metavar="CONFIG", help="a gate config, e.g. configs/offense5on4.yaml")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key (dotted path; value parsed as YAML); repeatable")
    p.set_defaults(handler=lambda args: (pretrain(args.config, args.set), 0)[1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mas pretrain")
    parser.add_argument("config", metavar="CONFIG")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    try:
        pretrain(args.config, args.set)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
