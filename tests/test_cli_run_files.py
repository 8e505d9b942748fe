"""``mas eval`` / ``mas watch`` on a run folder with a truncated snapshot, and ``mas train --resume`` of a
finished run, end to end as a user runs them: one ``error:`` line and exit 2, or "already complete";
the run folder's files untouched (every file's bytes, no file added) and no Ray started."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GATE = str(ROOT / "configs" / "offense5on4.yaml")
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def mas(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trainers.cli", *argv], cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=300)


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def gate_run(tmp_path_factory) -> Path:
    """A finished tiny 5-on-4 gate run (tables.mas and modules.mas), in process."""
    base = tmp_path_factory.mktemp("files")
    run = base / "run"
    sets = ["trials=6", "algo.pretrain.trials=40", f"algo.pretrain.cache={base / 'cache'}", "algo.image_every=0",
            "logging.tensorboard=false"]
    out = mas("train", GATE, "--run-dir", str(run), "--workers", "0", *sum((["--set", s] for s in sets), []),
              cwd=base)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (run / "tables.mas").is_file() and (run / "modules.mas").is_file()
    return run


@pytest.mark.parametrize("name", ["tables.mas", "modules.mas"])
@pytest.mark.parametrize("command", [["eval", "--trials", "2"], ["watch", "--out", "w.gif"]])
def test_eval_and_watch_of_a_truncated_snapshot_say_so_in_one_line(gate_run, tmp_path, name, command):
    run = tmp_path / "run"
    run.mkdir()
    for path, data in files(gate_run).items():
        (run / path).parent.mkdir(parents=True, exist_ok=True)
        (run / path).write_bytes(data)
    whole = (run / name).read_bytes()
    (run / name).write_bytes(whole[: len(whole) // 2])
    before = files(run)
    verb, *rest = command
    out = mas(verb, str(run), *rest, cwd=tmp_path)
    assert out.returncode == 2, out.stderr[-3000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in out.stderr, out.stderr
    assert name in lines[0] and "checksum mismatch" in lines[0], lines[0]
    assert files(run) == before and not (tmp_path / "w.gif").exists()


def test_resume_of_a_finished_run_touches_nothing(gate_run, tmp_path):
    """A run folder whose newest checkpoint holds every trial: "already complete", exit 0, every file's
    bytes as they were, no file added, and no Ray (asked for two workers, the command never imports it)."""
    before = files(gate_run)
    probe = ("import sys; sys.argv = ['mas', 'train', '--resume', %r, '--workers', '2']; "
             "from trainers.cli import main\n"
             "try:\n    main(sys.argv[1:])\nfinally:\n    print('ray imported' if 'ray' in sys.modules else 'no ray')"
             % str(gate_run))
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "already complete" in out.stderr and "Traceback" not in out.stderr
    assert out.stdout.strip().splitlines()[-1] == "no ray"
    assert files(gate_run) == before
    assert list(tmp_path.iterdir()) == []   # nor anything where it ran (no runs/, no gif)


def test_the_scaling_benchmark_times_mas_train_from_outside():
    """benchmarks/_outside.py: a `mas train` subprocess, its metrics.jsonl watched as it is written."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import _outside

    out = _outside.compare(Path(ROOT / "configs" / "pass3on1_random.yaml"), 30, {"in": ["--workers", "0"]}, 1,
                           sets=["logging.tensorboard=false"])
    mode = out["modes"]["in"]
    assert mode["wall_s_median"] > 0 and mode["trials_per_s_20_80_median"] > 0 and mode["cpu_s_median"] > 0
    assert mode["wall_vs_baseline"] == 1.0 and "in-process, 0 workers" in mode["placement"]
    split = mode["cpu_s_by_kind_median"]    # in process, the driver does all the work: no Ray process at all
    assert split["driver"] > 0 and split["workers"] == 0 and split["ray"] == 0
    assert "cpu s by process: driver" in _outside.summary(out) and "floor on" in _outside.summary(out)
    assert _outside.rate([(0.0, 0), (1.0, 2), (2.0, 8), (3.0, 10)], 10) == 6.0   # trials 2 -> 8 from 1 s to 2 s
