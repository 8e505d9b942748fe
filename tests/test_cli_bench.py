"""`mas bench`: lists the speed benchmarks of benchmarks/ with their first docstring line, runs one, refuses an
unknown one with exit 2."""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import pytest

from trainers.cli import main

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _benchmark_module(name: str):
    """A module of benchmarks/ (a script or its helper), imported as the scripts import each other."""
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    return importlib.import_module(name)


def test_bench_lists_and_runs_benchmarks(capsys):
    main(["bench"])
    listing = capsys.readouterr().out
    names = listing.split()
    assert "env_speed" in names
    assert "_gate_tables" not in names                 # a script's helper, not a benchmark
    assert "_gate_replay" not in names
    assert "gate_oracle" not in names and "gate_bounds" not in names     # studies, not speed benchmarks
    rows = dict(line.split(None, 1) for line in listing.splitlines())
    assert set(rows) == {p.stem for p in BENCHMARKS.glob("[!_]*.py")}
    assert rows["env_speed"].startswith("Env speed:")   # the module docstring's first line
    main(["bench", "env_speed", "--decisions", "30", "--games", "pass3on1"])
    out = capsys.readouterr().out
    assert "frames/s" in out and "pass3on1" in out
    main(["bench", "env_speed", "--decisions", "30", "--games", "pass3on1", "pass3on1_v1"])
    ratio = re.search(r"^pass3on1_v1 / pass3on1 frames/s: ([0-9.]+)$", capsys.readouterr().out, re.M)
    assert ratio and float(ratio.group(1)) > 0


def test_unknown_benchmark_exits_2_naming_it(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "no_such_bench"])
    assert exc.value.code == 2
    assert "no_such_bench" in capsys.readouterr().err


def test_learner_speed_replays_the_same_decisions(capsys):
    """The replay part plays the recorded env outputs back to a fresh team, which must pass every step the
    recorded actions (a replay that drifted raises instead of reporting a time)."""
    main(["bench", "learner_speed", "--trials", "12", "--skip-fig7", "--sweep-mb", "1"])
    out = capsys.readouterr().out
    assert "learner / env" in out
    # the learner time the target counts is part of the timed run's non-env time, not all of it
    learning = float(re.search(r"model update \+ planning \+ selection / env +([0-9.]+)%", out).group(1))
    rest = float(re.search(r"all but env time / env +([0-9.]+)%", out).group(1))
    assert 0 < learning < rest
    assert "replayed, nothing between the learner's calls" in out
    assert "replayed, a sweep over 1 MB after each env step" in out


def test_learner_speed_replay_refuses_other_decisions():
    learner_speed = _benchmark_module("learner_speed")
    log = []
    learner_speed._train(3, wrap=lambda env: learner_speed._Recording(env, log))
    k = next(i for i, (actions, _, _) in enumerate(log) if i > 1 and actions is not None)   # a step, not a reset
    log[k] = ({name: action + 1 for name, action in log[k][0].items()},) + log[k][1:]
    with pytest.raises(RuntimeError, match=f"replayed step {k}:"):
        learner_speed._train(3, wrap=lambda env: learner_speed._Replay(env, log))


def test_logging_speed_times_the_users_command_both_ways(capsys):
    """A tiny run of each variant (the 3-on-1 case: no pretraining) prints the shares it measured."""
    main(["bench", "logging_speed", "--only", "pass3on1_multi_schedule", "--pass-trials", "2", "--repeats", "1"])
    out = capsys.readouterr().out
    assert "pass3on1_multi_schedule" in out and "trials=2" in out
    for clock in ("wall", "cpu"):
        assert re.search(rf"{clock}: logging share \(t_default - t_off\) / t_default median +-?[0-9.]+%", out)
