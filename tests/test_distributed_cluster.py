"""A two-node Ray cluster on loopback (a head and a second `ray start --address` on this machine), and a
tiny modular config trained through `--address`. Both nodes are this test's own `ray start --block`
processes, stopped by their process groups in a `finally` (never a machine-wide `ray stop`)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

from tests.test_distributed import CFG, ROOT, TINY  # noqa: E402

pytestmark = pytest.mark.cluster

RAY = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
ENV = {**os.environ, "RAY_AUTH_MODE": "disabled", "RAY_USAGE_STATS_ENABLED": "0", "PYTHONPATH": str(ROOT)}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str], log: Path, cpus: int = 1) -> subprocess.Popen:
    return subprocess.Popen([RAY, "start", *args, f"--num-cpus={cpus}", "--node-ip-address=127.0.0.1",
                             "--disable-usage-stats", "--block"], stdout=log.open("w"), stderr=subprocess.STDOUT,
                            env=ENV, start_new_session=True)


def _wait_up(proc: subprocess.Popen, log: Path, timeout: float = 40.0) -> None:
    deadline = time.monotonic() + timeout
    while "Ray runtime started" not in log.read_text():
        assert proc.poll() is None, f"ray start exited:\n{log.read_text()[-3000:]}"
        assert time.monotonic() < deadline, f"ray start timed out:\n{log.read_text()[-3000:]}"
        time.sleep(0.2)


def _stop(proc: subprocess.Popen) -> None:
    """SIGKILL the node's process group (ray start, its GCS/raylet and their workers)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=10)


def _forget_cluster(port: int) -> None:
    """SIGKILLed nodes leave Ray's "current cluster" file behind, and a later plain ``ray.init()`` would
    try to join the dead cluster: remove it when it names ours."""
    marker = Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster"
    try:
        if marker.read_text().strip().endswith(f":{port}"):
            marker.unlink()
    except OSError:
        pass


def test_two_node_loopback_cluster_trains_through_address(tmp_path):
    if not Path(RAY).exists():
        pytest.skip("no `ray` command")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="mray")  # short: Ray's socket paths live under it
    nodes: list[subprocess.Popen] = []
    try:
        nodes.append(_start(["--head", f"--port={port}", "--include-dashboard=false", f"--temp-dir={temp}"],
                            tmp_path / "head.log"))
        _wait_up(nodes[0], tmp_path / "head.log")
        nodes.append(_start([f"--address=127.0.0.1:{port}"], tmp_path / "node2.log"))
        _wait_up(nodes[1], tmp_path / "node2.log")
        run = tmp_path / "run"
        sets = sum((["--set", s] for s in ["trials=6", *TINY]), [])
        out = subprocess.run([sys.executable, "-m", "trainers.cli", "train", CFG, "--run-dir", str(run),
                              "--address", f"127.0.0.1:{port}", "--workers", "2", "--batch", "3", *sets],
                             cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=90)
        assert out.returncode == 0, out.stderr[-3000:]
        assert "ray, 2 workers" in out.stderr
        trials = [json.loads(line)["trial"] for line in (run / "metrics.jsonl").read_text().splitlines()]
        assert trials == list(range(6))
        assert (run / "tables.mas").is_file()
    finally:
        for proc in reversed(nodes):
            _stop(proc)
        _forget_cluster(port)
        shutil.rmtree(temp, ignore_errors=True)


def test_cluster_that_loses_its_workers_checkpoints_and_says_how_to_resume(tmp_path):
    """Joined with --address, the node of both workers dies: the driver cannot restart a cluster, so it
    checkpoints what it merged and exits 1 with one line naming `mas train --resume`; with the node back,
    the resumed run ends as an uninterrupted one on the same schedule."""
    if not Path(RAY).exists():
        pytest.skip("no `ray` command")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="mray")
    nodes: dict[str, subprocess.Popen] = {}
    sets = sum((["--set", s] for s in ["trials=40", *TINY]), [])
    flags = ["--workers", "2", "--batch", "2", "--max-staleness", "2", "--checkpoint-every", "8"]

    def mas(*argv: str, address: bool = True) -> subprocess.Popen:
        where = ["--address", f"127.0.0.1:{port}"] if address else []
        return subprocess.Popen([sys.executable, "-m", "trainers.cli", "train", *argv, *where], cwd=ROOT, env=ENV,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    try:
        nodes["head"] = _start(["--head", f"--port={port}", "--include-dashboard=false", f"--temp-dir={temp}"],
                               tmp_path / "head.log", cpus=0)
        _wait_up(nodes["head"], tmp_path / "head.log")
        nodes["node2"] = _start([f"--address=127.0.0.1:{port}"], tmp_path / "node2.log", cpus=2)
        _wait_up(nodes["node2"], tmp_path / "node2.log")
        run = tmp_path / "run"
        child = mas(CFG, "--run-dir", str(run), *flags, *sets)
        metrics = run / "metrics.jsonl"
        deadline = time.monotonic() + 120
        while not (metrics.exists() and len(metrics.read_text().splitlines()) >= 12):
            assert child.poll() is None and time.monotonic() < deadline, child.stderr.read()[-3000:]
            time.sleep(0.02)
        _stop(nodes.pop("node2"))   # both workers' node, SIGKILLed
        _, err = child.communicate(timeout=240)
        assert child.returncode == 1, err[-3000:]
        last = err.strip().splitlines()[-1]
        assert last.startswith("error: ") and f"mas train --resume {run}" in last and "Traceback" not in err, err
        from trainers.distributed import checkpoint as ckpt

        assert ckpt.latest_checkpoint(run)["trials"] >= 8
        nodes["node2"] = _start([f"--address=127.0.0.1:{port}"], tmp_path / "node2b.log", cpus=2)
        _wait_up(nodes["node2"], tmp_path / "node2b.log")
        resumed = mas("--resume", str(run))
        _, err = resumed.communicate(timeout=240)
        assert resumed.returncode == 0, err[-3000:]
        calm = tmp_path / "calm"
        undisturbed = mas(CFG, "--run-dir", str(calm), *flags, *sets)
        _, err = undisturbed.communicate(timeout=240)
        assert undisturbed.returncode == 0, err[-3000:]
        from tests.test_distributed import records

        assert [r["trial"] for r in records(run)] == list(range(40))
        assert records(run) == records(calm)
    finally:
        for proc in reversed(list(nodes.values())):
            _stop(proc)
        _forget_cluster(port)
        shutil.rmtree(temp, ignore_errors=True)
