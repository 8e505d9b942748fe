"""The neural gate on the runner: 0 and 2 Ray workers give the same run at staleness 0, a killed worker
loses nothing, checkpoint and resume give the uninterrupted run, the learner's scalars and the hparams
reach TensorBoard, and ``mas eval`` / ``mas watch`` / ``mas compare`` work on its run folders; a corrupt
or mismatched network file is refused in one line."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("torchrl")
ray = pytest.importorskip("ray")

import mas  # noqa: E402
from trainers.cli import main  # noqa: E402
from trainers.config import load_config  # noqa: E402
from trainers.distributed import Options, checkpoint as ckpt, train as train_run  # noqa: E402
from trainers.registry import get_algo  # noqa: E402
from trainers.run_dir import RunContext, make_run_dir  # noqa: E402

from tests.test_distributed import records, same  # noqa: E402
from tests.test_distributed_gate import Logger  # noqa: E402
from tests.test_distributed_ray import _worker_pids  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NEURAL = str(ROOT / "configs" / "offense5on4_neural.yaml")
GATE = str(ROOT / "configs" / "offense5on4.yaml")
TRIALS = 10
ALGO = get_algo("neural_gate")


@pytest.fixture(scope="module")
def sets(tmp_path_factory) -> list[str]:
    cache = tmp_path_factory.mktemp("neural-cache")
    return [f"trials={TRIALS}", "algo.pretrain.trials=40", f"algo.pretrain.cache={cache}", "algo.image_every=0",
            "algo.hidden=[16]", "algo.replay.warmup=8", "algo.replay.batch_size=8", "algo.replay.capacity=200",
            "logging.tensorboard=true"]


@pytest.fixture(scope="module")
def local_ray():
    from trainers.distributed.ray_pool import runtime_env

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env())
    yield
    ray.shutdown()


def train(run: Path, sets: list[str], options: Options) -> Logger:
    config = load_config(NEURAL, sets)
    make_run_dir(config, run)
    with Logger(run) as logger:
        train_run(ALGO, config, RunContext(run, logger), options)
    return logger


@pytest.fixture(scope="module")
def in_process(tmp_path_factory, sets):
    run = tmp_path_factory.mktemp("neural") / "local"
    return run, train(run, sets, Options(workers=0))


def assert_same_run(a: tuple[Path, Logger], b: tuple[Path, Logger]) -> None:
    assert records(a[0]) == records(b[0])
    assert same(mas.load(a[0] / "tables.mas"), mas.load(b[0] / "tables.mas"))
    assert a[1].scalars == b[1].scalars


def test_0_and_2_workers_at_staleness_0_give_the_same_run(tmp_path, sets, in_process, local_ray):
    two = tmp_path / "two", train(tmp_path / "two", sets, Options(workers=2, batch=1, max_staleness=0))
    assert [r["trial"] for r in records(two[0])] == list(range(TRIALS))
    assert_same_run(in_process, two)
    tags = {tag for tag, _, _ in two[1].scalars}
    assert {"train/loss", "train/q_mean", "train/replay_size", "train/success_rate"} <= tags
    sizes = [v for tag, v, _ in two[1].scalars if tag == "train/replay_size"]
    assert sizes == sorted(sizes) and sizes[-1] == sum(r["steps"] for r in records(two[0]))
    gate = mas.load(two[0] / "tables.mas")["gate"]
    assert gate["kind"] == "NeuralGate" and gate["episodes"] == TRIALS and "learner" in gate


def test_a_killed_worker_loses_no_trial(tmp_path, sets, in_process, local_ray):
    sets = [*sets, "trials=24"]
    result: dict = {}

    def target():
        try:
            train(tmp_path / "killed", sets, Options(workers=2, batch=1, max_staleness=0, max_restarts=2))
        except BaseException as err:  # noqa: BLE001 - reported by the main thread
            result["error"] = err

    thread = threading.Thread(target=target)
    thread.start()
    metrics = tmp_path / "killed" / "metrics.jsonl"
    deadline = time.monotonic() + 180
    while not (metrics.exists() and len(metrics.read_text().splitlines()) >= 4):
        assert thread.is_alive() and time.monotonic() < deadline, result
        time.sleep(0.05)
    pids = _worker_pids("mas-worker-0-")
    os.kill(pids[0], signal.SIGKILL)
    thread.join(timeout=300)
    assert not thread.is_alive() and "error" not in result, result
    got = records(tmp_path / "killed")
    assert [r["trial"] for r in got] == list(range(24))   # exactly the configured trials, none twice
    assert got[:TRIALS] == records(in_process[0])          # and the run the schedule makes


def test_checkpoint_then_resume_is_the_uninterrupted_run(tmp_path, sets, in_process, capsys):
    flags = ["--workers", "0", "--checkpoint-every", "4", *sum((["--set", s] for s in sets), []),
             "--set", "logging.tensorboard=false"]
    cut = tmp_path / "cut"
    main(["train", NEURAL, "--run-dir", str(cut), *flags])
    assert [p.name for p in ckpt.list_checkpoints(cut)] == ["ckpt-000000008.mas", "ckpt-000000010.mas"]
    learner = ckpt.latest_checkpoint(cut)["learners"]["learner"]
    assert {"loss", "optim", "updater", "replay"} <= set(learner)   # target network, Adam, replay travel along
    ckpt.list_checkpoints(cut)[-1].unlink()   # "died" after trial 9 was logged, before its checkpoint
    (cut / "tables.mas").unlink()
    capsys.readouterr()
    main(["train", "--resume", str(cut)])
    assert "at trial 8 of 10" in capsys.readouterr().err
    assert records(cut) == records(in_process[0])
    assert same(mas.load(cut / "tables.mas"), mas.load(in_process[0] / "tables.mas"))


def test_end_to_end_train_eval_watch_compare_and_tensorboard(tmp_path, sets, capsys):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    flag = lambda s: sum((["--set", x] for x in s), [])  # noqa: E731
    main(["train", NEURAL, "--run-dir", str(tmp_path / "neural"), "--workers", "0", *flag(sets)])
    main(["train", GATE, "--run-dir", str(tmp_path / "gate"), "--workers", "0",
          *flag([s for s in sets if s.startswith(("trials", "algo.pretrain", "algo.image", "logging"))])])
    acc = EventAccumulator(str(tmp_path / "neural"))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"train/loss", "train/q_mean", "train/epsilon", "train/replay_size", "train/success_rate",
            "train/final_success"} <= tags
    assert "_hparams_/session_start_info" in acc.PluginTagToContent("hparams")
    capsys.readouterr()
    main(["eval", str(tmp_path / "neural"), "--trials", "3"])
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert last["trials"] == 3
    main(["watch", str(tmp_path / "neural"), "--out", str(tmp_path / "w.gif"), "--every", "10"])
    assert (tmp_path / "w.gif").stat().st_size > 0
    main(["compare", str(tmp_path / "neural"), str(tmp_path / "gate"), "--out", str(tmp_path / "cmp"),
          "--eval-trials", "3", "--workers", "1"])
    table = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert [g["label"] for g in table["groups"]] == ["neural_gate", "gate"]
    for g in table["groups"]:
        assert g["trials_to"]["20%"]["mean_curve"] is None or g["trials_to"]["20%"]["mean_curve"] <= TRIALS
        assert 0 <= g["greedy_success"]["mean"] <= 1 and g["decisions_per_s"]["mean"] > 0
    assert (tmp_path / "cmp" / "compare.png").stat().st_size > 0
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert "| neural_gate | 1 | 10 |" in md and "| gate | 1 | 10 |" in md
    # a corrupt and a mismatched network file: one line, exit 2
    tables = tmp_path / "neural" / "tables.mas"
    good = tables.read_bytes()
    tables.write_bytes(good[:-10] + bytes(10))
    for broken in ("corrupt", "mismatched"):
        capsys.readouterr()
        with pytest.raises(SystemExit) as exit_:
            main(["eval", str(tmp_path / "neural"), "--trials", "1"])
        err = capsys.readouterr().err.strip()
        assert exit_.value.code == 2 and err.startswith("error: ") and len(err.splitlines()) == 1
        assert ("checksum" if broken == "corrupt" else "not this run's gate") in err
        tables.write_bytes((tmp_path / "gate" / "tables.mas").read_bytes())   # a tabular gate's file
