"""Distributed training (trainers.distributed): in-process equivalence, the trial-order merge, checkpoints
and resume (SIGKILL), corrupt/failed checkpoints. No Ray here (see test_distributed_ray.py)."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import mas
from trainers.algorithms.modular.plugin import apply_trials
from trainers.algorithms.modular.team import TabularTeam
from trainers.cli import main as dmain
from trainers.config import load_config
from trainers.distributed import Options, checkpoint as ckpt, train
from trainers.distributed.workers import Worker
from trainers.registry import get_algo
from trainers.run_dir import MetricsLogger, RunContext, make_run_dir

ROOT = Path(__file__).resolve().parents[1]
CFG = str(ROOT / "configs" / "pass3on1_multi_schedule.yaml")
# a short schedule and an early module assignment so a few dozen trials exercise the whole learner
TINY = ["game.options.schedule_stage=6", "algo.learners.passer_0.min_experience=60", "logging.tensorboard=false"]


def records(run: Path) -> list[dict]:
    out = []
    for line in (run / "metrics.jsonl").read_text().splitlines():
        rec = json.loads(line)
        rec.pop("wall_s", None)
        out.append(rec)
    return out


def same(x, y) -> bool:
    if isinstance(x, dict):
        return isinstance(y, dict) and x.keys() == y.keys() and all(same(x[k], y[k]) for k in x)
    if isinstance(x, (list, tuple)):
        return isinstance(y, (list, tuple)) and len(x) == len(y) and all(same(a, b) for a, b in zip(x, y))
    if isinstance(x, np.ndarray):
        return isinstance(y, np.ndarray) and x.shape == y.shape and np.array_equal(x, y)
    return x == y


MODULAR = get_algo("modular")


def train_in_process(run: Path, trials: int, options: Options) -> dict:
    config = load_config(CFG, [f"trials={trials}", *TINY])
    make_run_dir(config, run)
    with MetricsLogger(run, tensorboard=False) as logger:
        return train(MODULAR, config, RunContext(run, logger), options)


def play_single_process(config, trials: int) -> tuple[list[dict], dict]:
    """The paper's single-process learner, written out: one team, one action stream, learning as it plays."""
    from trainers.algorithms.modular.plugin import record
    from trainers.games import make_env
    from trainers.seeding import episode_seed

    env = make_env(config.game)
    team = TabularTeam(env, config.algo.learners, config.seed)
    recs = [record(k, team.play_episode(env, episode_seed(config.seed, k), options={"trial": k}))
            for k in range(trials)]
    env.close()
    return recs, team.export()


def test_workers0_is_exactly_the_single_process_run(tmp_path):
    config = load_config(CFG, ["trials=16", *TINY])
    want, tables = play_single_process(config, 16)
    train_in_process(tmp_path / "dist", 16, Options(workers=0, checkpoint_every=0))
    assert records(tmp_path / "dist") == want
    assert same(mas.load(tmp_path / "dist" / "tables.mas")["learners"], tables)
    assert [p.name for p in ckpt.list_checkpoints(tmp_path / "dist")] == ["ckpt-000000016.mas"]  # the final one
    # checkpoints do not perturb a run (snapshots keep the sweep queue and entry order): any cadence, the same run
    train_in_process(tmp_path / "every5", 16, Options(workers=0, checkpoint_every=5))
    assert records(tmp_path / "every5") == want
    assert same(mas.load(tmp_path / "every5" / "tables.mas"), mas.load(tmp_path / "dist" / "tables.mas"))


def test_master_replay_reproduces_the_worker_tables():
    """Where no module can be assigned, the learner applying a worker's transitions to the tables the
    worker started from ends in the worker's own end state (the merge loses nothing and adds nothing)."""
    config = load_config(CFG, ["trials=8", *TINY, "algo.learners.passer_0.max_modules=1"])
    worker = Worker(MODULAR, config.model_dump(mode="json"))
    try:
        master = TabularTeam(worker.env, config.algo.learners, config.seed)
        start = master.export()
        out = worker.run_batch([0, 1, 2, 3, 4, 5], 0, pickle.dumps(start))
        assert [r[0] for r in out["results"]] == list(range(6))
        assert all(len(r[2]["transitions"]["passer_0"]) > 0 for r in out["results"])
        for _trial, _rec, experience in out["results"]:
            apply_trials(master, [experience["transitions"]])
        assert same(master.export(), worker.player.team.export())
        again = worker.run_batch([0, 1, 2, 3, 4, 5], 0, pickle.dumps(start))  # a re-run batch gives the same results
        assert [r[1]["outcome"] for r in again["results"]] == [r[1]["outcome"] for r in out["results"]]
        assert same([r[2]["transitions"] for r in again["results"]], [r[2]["transitions"] for r in out["results"]])
    finally:
        worker.close()


def test_module_assignment_is_the_learners():
    """A worker's copy learns but assigns no module (its tables lack the other workers' latest trials,
    which look like a new situation); the master, replaying every trial in order, does: here the
    schedule switches sides after 6 trials and the master assigns a second module during the batch
    that the worker played with one. The worker's next batch starts from the master's two."""
    config = load_config(CFG, ["trials=8", *TINY])
    worker = Worker(MODULAR, config.model_dump(mode="json"))
    try:
        master = TabularTeam(worker.env, config.algo.learners, config.seed)
        out = worker.run_batch([0, 1, 2, 3, 4, 5, 6, 7], 0, pickle.dumps(master.export()))
        assert {r[1]["passer_0"]["n_modules"] for r in out["results"]} == {1}
        for _trial, _rec, experience in out["results"]:
            apply_trials(master, [experience["transitions"]])
        assert master.agents["passer_0"].n_modules == 2
        assert worker.player.team.agents["passer_0"].n_modules == 1
        worker.player.load(master.export())
        agent = worker.player.team.agents["passer_0"]
        assert agent.n_modules == 2 and agent.assign_modules is False
    finally:
        worker.close()


def test_published_master_loads_as_an_exact_private_copy():
    """What the learner ships (``MODULAR.publish``, pickled) is the master itself: a worker loads copies
    equal to it, sweep queue included, learns on them without touching the master, and plays exactly as
    on a second copy of the same version."""
    # no sweep budget: the master's sweep queue keeps what a rewarded transition queued (below), so the
    # copy must carry a non-empty queue over
    config = load_config(CFG, ["trials=8", *TINY, "algo.learners.passer_0.n_backups=0",
                               "algo.learners.passer_0.episode_backups=0"])
    worker = Worker(MODULAR, config.model_dump(mode="json"))
    other = Worker(MODULAR, config.model_dump(mode="json"))
    try:
        master = TabularTeam(worker.env, config.algo.learners, config.seed)
        for _trial, _rec, experience in worker.run_batch([0, 1, 2], 0, pickle.dumps(master.export()))["results"]:
            apply_trials(master, [experience["transitions"]])
        s, a, _r, s2, tau, _done = experience["transitions"]["passer_0"][0]
        master.agents["passer_0"].observe(s, a, 1.0, s2, tau)
        blob = pickle.dumps(MODULAR.publish(master), protocol=5)
        before = master.export()
        worker.player.load(pickle.loads(blob))
        copy = worker.player.team.agents["passer_0"]
        assert copy is not master.agents["passer_0"] and copy.assign_modules is False
        assert same(worker.player.team.export(), before)
        mine, theirs = copy.modules[0].planner, master.agents["passer_0"].modules[0].planner
        queued = int(theirs._ctl[0])
        assert queued > 0 and int(mine._ctl[0]) == queued and len(mine._heap) == len(theirs._heap)
        assert np.array_equal(mine._heap[:queued], theirs._heap[:queued])   # rows past the size are never read
        out = worker.run_batch([3, 4, 5], 1, blob)
        assert same(master.export(), before)                   # the worker learned on its own copy
        assert not same(worker.player.team.export(), before)
        again = other.run_batch([3, 4, 5], 1, blob)
        played = [[({k: v for k, v in rec.items() if k != "wall_s"}, {name: rows.tolist() for name, rows in exp["transitions"].items()})
                   for _, rec, exp in o["results"]] for o in (out, again)]
        assert played[0] == played[1]
    finally:
        worker.close()
        other.close()


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "trainers.cli", "train", *args]


def test_sigkill_and_resume_is_identical_to_an_uninterrupted_run(tmp_path):
    trials, every = 40, 5
    common = ["--workers", "0", "--checkpoint-every", str(every), "--set", f"trials={trials}",
              *sum((["--set", s] for s in TINY), [])]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    killed = tmp_path / "killed"
    proc = subprocess.Popen(_cli(CFG, "--run-dir", str(killed), *common), cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (killed / "checkpoints" / "ckpt-000000015.mas").exists():  # a few checkpoints in
            assert proc.poll() is None and time.monotonic() < deadline, "the run ended before it was killed"
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "tables.mas").exists()
    before = len(records(killed))
    assert before >= 15
    dmain(["train", "--resume", str(killed)])  # workers 0, checkpoint_every: the checkpoint's

    whole = tmp_path / "whole"
    dmain(["train", CFG, "--run-dir", str(whole), *common])
    got, want = records(killed), records(whole)
    assert [r["trial"] for r in got] == list(range(trials))  # every trial exactly once
    assert got == want
    assert same(mas.load(killed / "tables.mas"), mas.load(whole / "tables.mas"))


def test_resume_of_a_finished_run_changes_nothing(tmp_path):
    run = tmp_path / "run"
    train_in_process(run, 6, Options(workers=0, checkpoint_every=4))
    first = (run / "metrics.jsonl").read_bytes()
    dmain(["train", "--resume", str(run), "--workers", "0"])
    assert (run / "metrics.jsonl").read_bytes() == first


def test_corrupt_checkpoint_is_a_clear_error_naming_the_file(tmp_path, capsys):
    run = tmp_path / "run"
    train_in_process(run, 10, Options(workers=0, checkpoint_every=4))
    files = ckpt.list_checkpoints(run)
    assert [p.name for p in files] == ["ckpt-000000008.mas", "ckpt-000000010.mas"]  # the last two kept
    newest = files[-1]
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])  # truncated
    with pytest.raises(ckpt.CheckpointError, match=r"ckpt-000000010\.mas is corrupt.*ckpt-000000008\.mas is kept"):
        ckpt.latest_checkpoint(run)
    with pytest.raises(SystemExit) as exc:
        dmain(["train", "--resume", str(run), "--workers", "0"])
    assert exc.value.code == 2
    assert "ckpt-000000010.mas is corrupt" in capsys.readouterr().err
    assert ckpt.load_checkpoint(files[0])["trials"] == 8  # the previous one is intact
    newest.unlink()  # following the hint resumes from the previous checkpoint
    dmain(["train", "--resume", str(run), "--workers", "0"])
    assert [r["trial"] for r in records(run)] == list(range(10))


def test_failed_checkpoint_write_keeps_the_previous_one(tmp_path, monkeypatch):
    run = tmp_path / "run"
    train_in_process(run, 4, Options(workers=0, checkpoint_every=2))
    files = ckpt.list_checkpoints(run)
    contents = {p: p.read_bytes() for p in files}

    def failing_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError):
        ckpt.save_checkpoint(run, {**ckpt.load_checkpoint(files[-1]), "trials": 6})
    monkeypatch.undo()
    assert ckpt.list_checkpoints(run) == files
    assert {p: p.read_bytes() for p in files} == contents
    assert not [p for p in (run / "checkpoints").iterdir() if p.name.startswith(".tmp")]
    assert ckpt.latest_checkpoint(run)["trials"] == 4


def test_options_are_validated():
    from trainers.errors import ConfigError

    for bad in (dict(workers=-1), dict(batch=0), dict(max_staleness=-2), dict(keep=0), dict(checkpoint_every=-1)):
        with pytest.raises(ConfigError):
            Options(**bad)
    assert Options(batch=4).lag(3) == 2 and Options(batch=4, max_staleness=5).lag(3) == 1
    assert Options(batch=4, max_staleness=0).lag(8) == 0
    # defaults: batch 8 on 1-2 workers (staleness 0, 8), from 3 workers batch 1 and the least staleness
    # that keeps every worker busy, workers - 1; a given bound takes the largest batch up to 8 within it
    assert [Options().schedule(n) for n in (1, 2, 3, 4, 8, 64)] == [(8, 0), (8, 8), (1, 2), (1, 3), (1, 7), (1, 63)]
    assert Options(max_staleness=4).schedule(3) == (2, 4) and Options(max_staleness=0).schedule(4) == (1, 0)
    assert Options(max_staleness=8).schedule(4) == (2, 8) and Options(max_staleness=5).schedule(1) == (8, 5)
    # checkpoints: by default 100 trials per worker (100 in process), else as given (0: only the final one)
    assert [Options().checkpoint_interval(n) for n in (0, 1, 2, 64)] == [100, 100, 200, 6400]
    assert Options(checkpoint_every=7).checkpoint_interval(64) == 7 and Options(checkpoint_every=0).checkpoint_interval(2) == 0
