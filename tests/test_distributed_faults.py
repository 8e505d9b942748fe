"""Faults on Ray, as a user meets them: every worker killed at once, the embedded Ray's node killed (its
raylet, or the dashboard agent whose death takes the node down), a worker that cannot be constructed.
The run goes on (or stops with one ``error:`` line), every trial is logged once, and the run is the one
an undisturbed run gives."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from trainers import registry  # noqa: E402
from trainers.cli import main  # noqa: E402
from trainers.distributed import Options  # noqa: E402

from tests._broken_plugin import Broken  # noqa: E402
from tests.test_distributed import CFG, ROOT, TINY, records  # noqa: E402
from tests.test_distributed_ray import _worker_pids, train  # noqa: E402

PASS = str(ROOT / "configs" / "pass3on1_random.yaml")
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "RAY_USAGE_STATS_ENABLED": "0"}
FLAGS = ["--workers", "2", "--batch", "2", "--max-staleness", "2", "--checkpoint-every", "0"]


@pytest.fixture(scope="module")
def local_ray():
    from trainers.distributed.ray_pool import runtime_env

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env())
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def calm(tmp_path_factory, local_ray) -> list[dict]:
    """The undisturbed run at FLAGS' schedule (40 trials)."""
    run = tmp_path_factory.mktemp("calm") / "run"
    train(run, 40, Options(workers=2, batch=2, max_staleness=2, checkpoint_every=0))
    return records(run)


def _wait_for_lines(metrics: Path, n: int, alive, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not (metrics.exists() and len(metrics.read_text().splitlines()) >= n):
        assert alive() and time.monotonic() < deadline, "the run ended or stalled before the fault"
        time.sleep(0.02)


def test_every_worker_killed_at_once_is_restarted_and_the_run_is_the_same(tmp_path, calm):
    result: dict = {}

    def target():
        try:
            result["summary"], _ = train(tmp_path / "run", 40, Options(workers=2, batch=2, max_staleness=2,
                                                                       checkpoint_every=0, max_restarts=2))
        except BaseException as err:  # noqa: BLE001 - reported by the main thread
            result["error"] = err

    thread = threading.Thread(target=target)
    thread.start()
    _wait_for_lines(tmp_path / "run" / "metrics.jsonl", 6, thread.is_alive)
    pids = _worker_pids("mas-worker-")
    assert len(pids) == 2
    for pid in pids:
        os.kill(pid, signal.SIGKILL)   # both at once: both batches in flight die
    thread.join(timeout=180)
    assert not thread.is_alive() and "error" not in result, result
    assert result["summary"]["restarts"] >= 2
    assert records(tmp_path / "run") == calm


def _descendants(root: int) -> dict[int, list[str]]:
    """pid -> argv of every process below ``root`` (Linux /proc)."""
    parent, argv = {}, {}
    for name in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = Path(f"/proc/{name}/stat").read_bytes()
            argv[int(name)] = Path(f"/proc/{name}/cmdline").read_bytes().decode(errors="replace").split("\0")
        except OSError:
            continue
        parent[int(name)] = int(stat[stat.rindex(b")") + 2:].split()[1])
    out, todo = {}, [root]
    while todo:
        pid = todo.pop()
        todo.extend(p for p, pp in parent.items() if pp == pid and p not in out)
        if pid != root:
            out[pid] = argv.get(pid, [])
    return out


def _node_process(driver: int, which: str) -> int:
    """The pid of the embedded Ray's ``raylet``, or of its ``ray::DashboardAgent``, under ``driver``."""
    for pid, argv in _descendants(driver).items():
        if (which == "raylet" and Path(argv[0]).name == "raylet") or argv[0] == which:
            return pid
    raise AssertionError(f"no {which} under {driver}: {_descendants(driver)}")


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds Ray's processes through /proc")
@pytest.mark.parametrize("which", ["raylet", "ray::DashboardAgent"])
def test_embedded_ray_whose_node_dies_is_started_again_and_the_run_is_the_same(tmp_path, calm, which):
    """``mas train`` on its embedded Ray; mid-run its node dies (the raylet SIGKILLed, or the dashboard
    agent, which the raylet does not outlive): the run goes on on a new Ray, no traceback."""
    run = tmp_path / "run"
    child = subprocess.Popen([sys.executable, "-m", "trainers.cli", "train", CFG, "--run-dir", str(run), *FLAGS,
                              *sum((["--set", s] for s in ["trials=40", *TINY]), [])],
                             cwd=tmp_path, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_lines(run / "metrics.jsonl", 6, lambda: child.poll() is None)
        os.kill(_node_process(child.pid, which), signal.SIGKILL)
        _, err = child.communicate(timeout=300)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 0, err[-3000:]
    # the driver starts its Ray again, or (when Ray ended the driver's process with it) the command starts
    # the driver again, which resumes the run folder
    assert "Traceback" not in err, err[-3000:]
    assert ("starting the embedded Ray again (1 of 3)" in err
            or "the driver died with its embedded Ray" in err and "(1 of 3)" in err), err[-3000:]
    assert records(run) == calm


def _plugin(tmp_path: Path, monkeypatch):
    """A plug-in algorithm whose module only the driver can import (its folder is on this process's
    sys.path, not on the workers')."""
    (tmp_path / "mas_test_unimportable.py").write_text(
        "from typing import Literal\n"
        "from trainers.algorithms.random_policy import RandomAlgoConfig, RandomAlgorithm\n"
        "class Config(RandomAlgoConfig):\n    name: Literal['unimportable'] = 'unimportable'\n"
        "class Unimportable(RandomAlgorithm):\n    name = 'unimportable'\n    config = Config\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import mas_test_unimportable

    return mas_test_unimportable.Unimportable()


@pytest.mark.parametrize("kind", ["unimportable", "broken_player"])
def test_a_worker_that_cannot_be_constructed_stops_the_run_in_one_line(tmp_path, monkeypatch, capsys, local_ray,
                                                                        kind):
    algorithm = _plugin(tmp_path, monkeypatch) if kind == "unimportable" else Broken()
    monkeypatch.setattr(registry, "_ALGOS", dict(registry._ALGOS))
    registry.register(algorithm)
    t0 = time.monotonic()
    with pytest.raises(SystemExit) as exc:
        main(["train", PASS, "--run-dir", str(tmp_path / "run"), "--workers", "2", "--set", f"algo.name={kind}",
              "--set", "trials=4", "--set", "logging.tensorboard=false"])
    err = capsys.readouterr().err.strip().splitlines()
    assert time.monotonic() - t0 < 120   # at once, not after restarts
    last = err[-1]
    assert last.startswith("error: a Ray worker could not be constructed: ") and "Traceback" not in "\n".join(err)
    if kind == "unimportable":
        assert exc.value.code == 2 and "ModuleNotFoundError: No module named 'mas_test_unimportable'" in last
    else:
        assert exc.value.code == 1 and "RuntimeError: no player today" in last, last
    assert not any("died" in line for line in err)   # no restart loop


def test_ray_run_resumed_from_a_mid_run_checkpoint_is_the_uninterrupted_run(tmp_path, calm):
    """A checkpoint holds the schedule's position and the versions the next batches play on (lag 1 here:
    batch j plays on the master of batches < j - 1), so resuming from it gives the same run."""
    import mas
    from trainers.distributed import checkpoint as ckpt

    run = tmp_path / "run"
    options = Options(workers=2, batch=2, max_staleness=2, checkpoint_every=10)
    train(run, 40, options)
    tables = mas.load(run / "tables.mas")
    for newest in ckpt.list_checkpoints(run):   # back to trial 30: as if it died after merging trial 31
        if newest.name != "ckpt-000000030.mas":
            newest.unlink()
    (run / "tables.mas").unlink()
    state = ckpt.latest_checkpoint(run)
    assert state["schedule"] == {"batch": 2, "lag": 1, "batches": 15} and [v for v, _ in state["published"]] == [14, 15]
    main(["train", "--resume", str(run)])   # its workers, batch and staleness from the checkpoint
    assert records(run) == calm
    from tests.test_distributed import same

    assert same(mas.load(run / "tables.mas"), tables)
