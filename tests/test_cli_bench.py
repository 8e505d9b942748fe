"""`mas bench`: lists and runs the scripts in benchmarks/, refuses an unknown one with exit 2."""

from __future__ import annotations

import pytest

from trainers.cli import main


def test_bench_lists_and_runs_benchmarks(capsys):
    main(["bench"])
    names = capsys.readouterr().out.split()
    assert "env_speed" in names
    main(["bench", "env_speed", "--decisions", "30", "--games", "pass3on1"])
    out = capsys.readouterr().out
    assert "frames/s" in out and "pass3on1" in out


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
    assert "replayed, nothing between the learner's calls" in out
    assert "replayed, a sweep over 1 MB after each env step" in out


def test_learner_speed_replay_refuses_other_decisions():
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import learner_speed

    log = []
    learner_speed._train(3, wrap=lambda env: learner_speed._Recording(env, log))
    k = next(i for i, (actions, _, _) in enumerate(log) if i > 1 and actions is not None)   # a step, not a reset
    log[k] = ({name: action + 1 for name, action in log[k][0].items()},) + log[k][1:]
    with pytest.raises(RuntimeError, match=f"replayed step {k}:"):
        learner_speed._train(3, wrap=lambda env: learner_speed._Replay(env, log))
