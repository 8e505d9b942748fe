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
