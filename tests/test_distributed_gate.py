"""The 5-on-4 gate on the distributed runner: Ray workers (2 CPUs), the worker count and the staleness
bound, equality with the single-process run, ``--workers 0`` checkpoints and ``--resume``, ``mas eval``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import mas
from trainers.cli import main
from trainers.config import load_config
from trainers.distributed import Options, checkpoint as ckpt, train as train_run
from trainers.registry import get_algo
from trainers.run_dir import MetricsLogger, RunContext, make_run_dir

from tests.test_distributed import records, same

ROOT = Path(__file__).resolve().parents[1]
CFG = str(ROOT / "configs" / "offense5on4.yaml")
NO_IMAGES = ["algo.image_every=0"]  # rendering is the slow part of these tiny runs


@pytest.fixture(scope="module")
def sets(tmp_path_factory) -> list[str]:
    """A tiny gate config (as tests/test_gate.py's short run): 40 pretrain episodes, cached once here.
    TensorBoard on in the config so trials 0 and 11 are rendered (``train/episode``); the test loggers
    keep scalars and images in memory instead of writing events."""
    cache = tmp_path_factory.mktemp("gate-cache")
    return ["trials=12", "algo.pretrain.trials=40", f"algo.pretrain.cache={cache}", "algo.image_every=11",
            "algo.window=4", "logging.tensorboard=true"]


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    from trainers.distributed.ray_pool import runtime_env

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env())
    yield
    ray.shutdown()


class Logger(MetricsLogger):
    """No event files; keeps the scalars and images it was given."""

    takes_scalars = True  # as a TensorBoard logger: the trial logs compute their scalars for it

    def __init__(self, run_dir):
        super().__init__(run_dir, tensorboard=False)
        self.scalars: list[tuple[str, float, int]] = []
        self.images: dict[int, np.ndarray] = {}

    def scalar(self, tag, value, step):
        if tag.startswith("train/"):
            self.scalars.append((tag, float(value), step))

    def image(self, tag, image, step):
        assert tag == "train/episode"
        self.images[step] = np.asarray(image)


GATE = get_algo("gate")


def single_process(config, ctx) -> None:
    """The paper's single-process gate run, written out: one team plays every trial and learns it."""
    shared = GATE.setup(config, ctx.run_dir)
    env = GATE.make_env(config, playing=True)
    player, trial_log = GATE.player(config, env, shared), GATE.trial_log(config)
    for k in range(config.trials):
        trial, rec, experience = player.play(env, k)
        ctx.logger.write(rec)
        trial_log.log(ctx.logger, trial, rec, experience)
    env.close()
    GATE.save(ctx.run_dir, config, player.export(), shared)


def train(run: Path, sets: list[str], options: Options | None) -> Logger:
    """``options`` None: the single-process run; else the runner."""
    config = load_config(CFG, sets)
    make_run_dir(config, run)
    with Logger(run) as logger:
        ctx = RunContext(run, logger)
        if options is None:
            single_process(config, ctx)
        else:
            train_run(GATE, config, ctx, options)
    return logger


def tables(run: Path) -> dict:
    return mas.load(run / "tables.mas")


def assert_same_run(a: tuple[Path, Logger], b: tuple[Path, Logger]) -> None:
    (run_a, log_a), (run_b, log_b) = a, b
    assert records(run_a) == records(run_b)
    assert same(tables(run_a), tables(run_b))
    assert log_a.scalars == log_b.scalars  # train/{success,failure,draw}_rate, train/action_freq/*
    assert log_a.images.keys() == log_b.images.keys()
    assert all(np.array_equal(log_a.images[k], log_b.images[k]) for k in log_a.images)


def test_gate_staleness_0_on_1_and_2_ray_workers_is_the_single_process_run(tmp_path, sets, local_ray):
    single = tmp_path / "single", train(tmp_path / "single", sets, None)
    one = tmp_path / "one", train(tmp_path / "one", sets, Options(workers=1, batch=3, max_staleness=0,
                                                                   checkpoint_every=6))
    two = tmp_path / "two", train(tmp_path / "two", sets, Options(workers=2, batch=3, max_staleness=0,
                                                                   checkpoint_every=6))
    assert [r["trial"] for r in records(two[0])] == list(range(12))
    assert sorted(single[1].images) == [0, 11]
    assert_same_run(single, one)
    assert_same_run(single, two)
    assert {tag for tag, _, _ in two[1].scalars} >= {"train/success_rate", "train/action_freq/dribble_shoot"}
    assert tables(two[0])["gate"]["visits"].sum() == sum(r["steps"] for r in records(two[0]))


def test_gate_on_2_ray_workers_with_staleness_logs_every_trial_once_and_evaluates(tmp_path, sets, local_ray, capsys):
    options, sets = dict(batch=2, max_staleness=2, checkpoint_every=0), [*sets, *NO_IMAGES]
    two = tmp_path / "two", train(tmp_path / "two", sets, Options(workers=2, **options))
    got = records(two[0])
    assert [r["trial"] for r in got] == list(range(12))  # every trial exactly once, in order
    assert all(sum(r["actions"].values()) == r["steps"] for r in got)
    one = tmp_path / "one", train(tmp_path / "one", sets, Options(workers=1, **options))
    assert_same_run(one, two)  # a function of (config, batch, staleness), not of the worker count
    # the run folder has what the single-process run writes: mas eval works on it
    assert mas.load(two[0] / "modules.mas")["kind"] == "GateBehaviours"
    assert tables(two[0])["kind"] == "GateRun" and tables(two[0])["gate"]["Q"].shape == (512, 5)
    main(["eval", str(two[0]), "--trials", "3"])
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert last["trials"] == 3 and last["success"] + last["failure"] + last["draw"] == pytest.approx(1.0)


def test_restarted_gate_worker_gets_the_modules_again(tmp_path, sets, local_ray):
    """The modules reach a worker once, at construction (ray.put by the driver); an actor restarted
    after a SIGKILL gets them again and plays the same trials the same way."""
    import os
    import signal

    import pickle

    import ray

    from trainers.distributed.workers import pack, remote_worker_class

    config = load_config(CFG, [*sets, "algo.image_every=2"])  # trial 4 is rendered
    shared = GATE.setup(config, tmp_path)
    assert (tmp_path / "modules.mas").is_file()
    tables = pickle.dumps(GATE.master(config, GATE.make_env(config, playing=False), shared).export())
    shared_ref = ray.put(pack(shared))  # held, as the driver holds it for the whole run (else no restart)
    actor = remote_worker_class(1).remote(pack(GATE), config.model_dump(mode="json"), shared_ref)
    try:
        before = ray.get(actor.run_batch.remote([4, 5], 0, tables))
        os.kill(before["pid"], signal.SIGKILL)
        after = ray.get(actor.run_batch.options(max_task_retries=-1).remote([4, 5], 0, tables))
    finally:
        ray.kill(actor)
    assert after["pid"] != before["pid"]
    strip = lambda out: [(k, {f: v for f, v in rec.items() if f != "wall_s"}, exp["decisions"])  # noqa: E731
                         for k, rec, exp in out["results"]]
    assert same(strip(after), strip(before)) and len(strip(after)[0][2]) > 0
    assert np.array_equal(after["results"][0][2]["image"], before["results"][0][2]["image"])  # trial 4's


def test_gate_workers_0_is_the_single_process_run_checkpointed_and_resumes_to_it(tmp_path, sets, capsys):
    """``--workers 0`` of a gate config: its single-process run, checkpointed; a run cut back to an earlier
    checkpoint (as after a crash) and resumed logs every trial once and ends identical, scalar windows too."""
    single = tmp_path / "single", train(tmp_path / "single", sets, None)
    whole = tmp_path / "whole", train(tmp_path / "whole", sets, Options(workers=0, checkpoint_every=4))
    assert_same_run(single, whole)

    flags = ["--workers", "0", "--checkpoint-every", "4", *sum((["--set", s] for s in sets), []),
             "--set", "logging.tensorboard=false"]  # no event files (nor torch) here; same records and tables
    cut = tmp_path / "cut"
    main(["train", CFG, "--run-dir", str(cut), *flags])
    assert [p.name for p in ckpt.list_checkpoints(cut)] == ["ckpt-000000008.mas", "ckpt-000000012.mas"]
    ckpt.list_checkpoints(cut)[-1].unlink()  # "died" after trial 11 was logged, before its checkpoint
    (cut / "tables.mas").unlink()
    assert len(ckpt.latest_checkpoint(cut)["trial_log"]["recent"]) == 4  # the train/*_rate window travels along
    capsys.readouterr()
    main(["train", "--resume", str(cut)])
    err = capsys.readouterr().err
    assert "at trial 8 of 12" in err and f"modules loaded from {cut / 'modules.mas'}" in err
    assert [r["trial"] for r in records(cut)] == list(range(12))
    assert records(cut) == records(whole[0]) and same(tables(cut), tables(whole[0]))

    ckpt.list_checkpoints(whole[0])[-1].unlink()  # the same in memory: the resumed run's scalars and images
    with Logger(whole[0]) as logger:
        train_run(GATE, load_config(whole[0] / "config.yaml"), RunContext(whole[0], logger),
                  Options(workers=0, checkpoint_every=4))
    assert logger.scalars == [s for s in whole[1].scalars if s[2] >= 8] and sorted(logger.images) == [11]
    assert records(whole[0]) == records(cut)
