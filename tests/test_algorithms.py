"""The algorithm contract, for every registered algorithm: it trains a few trials in process and on 2 Ray
workers, its learned state exports and loads back, and a finished run evaluates. And a gate learner added
as one class plus one config value (a gate that always shoots)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import pytest

import mas
from trainers import registry
from trainers.algorithms.gate import gate_algorithm
from trainers.algorithms.gate.behaviours import SHOOT
from trainers.algorithms.gate.config import GateConfig
from trainers.config import load_config, validate_config
from trainers.distributed import Options, checkpoint as ckpt, train
from trainers.run_dir import MetricsLogger, RunContext, make_run_dir

from tests.test_distributed import records, same

ROOT = Path(__file__).resolve().parents[1]
TRIALS = 6


def smoke_config(name: str, cache: Path):
    """A config of algorithm ``name`` that trains in seconds (every registered algorithm needs one here)."""
    quiet = [f"trials={TRIALS}", "logging.tensorboard=false"]
    gate = ["algo.pretrain.trials=40", f"algo.pretrain.cache={cache}", "algo.image_every=0"]
    configs = {
        "random": ("pass3on1_random.yaml", []),
        "modular": ("pass3on1_multi_schedule.yaml", ["game.options.schedule_stage=3"]),
        "gate": ("offense5on4.yaml", gate),
        "neural_gate": ("offense5on4_neural.yaml", [*gate, "algo.hidden=[16]", "algo.replay.warmup=8",
                                                    "algo.replay.batch_size=8", "algo.replay.capacity=200"]),
    }
    if name not in configs and name.startswith("test_"):   # a gate learner a test registered: the gate's
        data = load_config(ROOT / "configs" / "offense5on4.yaml", [*quiet, *gate]).model_dump(mode="json")
        data["algo"] = {k: v for k, v in data["algo"].items() if k in GateConfig.model_fields} | {"name": name}
        return validate_config(data)   # the gate config's shared keys, algo.name the new learner
    if name not in configs:
        pytest.fail(f"algorithm {name!r} has no smoke config in tests/test_algorithms.py: add one")
    path, sets = configs[name]
    return load_config(ROOT / "configs" / path, [*quiet, *sets])


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("modules")


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    from trainers.distributed.ray_pool import runtime_env

    env = runtime_env()   # and this folder: workers unpickle the test's own gate learner from this module
    env["env_vars"]["PYTHONPATH"] += f":{Path(__file__).parent}"
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=env)
    yield
    ray.shutdown()


def run(algorithm, config, run_dir: Path, options: Options) -> dict:
    make_run_dir(config, run_dir)
    with MetricsLogger(run_dir, tensorboard=False) as logger:
        return train(algorithm, config, RunContext(run_dir, logger), options)


@pytest.mark.parametrize("name", registry.algo_names())
def test_algorithm_trains_in_process_and_on_ray_exports_loads_and_evaluates(name, tmp_path, cache, local_ray):
    algorithm = registry.get_algo(name)
    config = smoke_config(name, cache)
    local = run(algorithm, config, tmp_path / "local", Options(workers=0))
    remote = run(algorithm, config, tmp_path / "ray", Options(workers=2, batch=2))
    assert (local["mode"], remote["mode"], remote["workers"]) == ("in-process", "ray", 2)
    for folder in ("local", "ray"):
        got = records(tmp_path / folder)
        assert [r["trial"] for r in got] == list(range(TRIALS))
        assert all(r["outcome"] in ("success", "failure", "draw") for r in got)
    # the learned state: the final checkpoint's export loads into a fresh master and exports the same
    learned = ckpt.latest_checkpoint(tmp_path / "ray")["learners"]
    shared = algorithm.setup(config, tmp_path / "ray")
    env = algorithm.make_env(config, playing=False)
    master = algorithm.master(config, env, shared)
    master.load(learned)
    assert same(master.export(), learned)
    env.close()
    out = algorithm.evaluate(config, tmp_path / "ray", trials=3, epsilon=0.0, restrict={}, seed=1)
    assert [t["outcome"] in ("success", "failure", "draw") for t in out["trials"]] == [True] * 3


class AlwaysShootConfig(GateConfig):
    name: Literal["test_always_shoot"] = "test_always_shoot"


class AlwaysShoot:
    """A gate learner that learns nothing and always dribble-shoots: the whole of a new gate learner."""

    def __init__(self, algo, spec):
        self.agents = spec.agents

    def act(self, agent, features, epsilon, rng):
        assert len(features.values) == 9 and features.obs.shape == (36,) and len(features.bits) == 9
        return SHOOT

    def learn_episode(self, decisions):
        self.seen = [d.action for d in decisions]

    def export(self) -> dict:
        return {"kind": "AlwaysShoot", "agents": list(self.agents)}

    def load(self, snapshot: dict) -> None:
        assert snapshot["kind"] == "AlwaysShoot"


def test_a_gate_learner_is_one_class_and_one_config_value(tmp_path, cache, local_ray):
    algorithm = registry.register(gate_algorithm("test_always_shoot", AlwaysShootConfig, AlwaysShoot))
    try:
        config = smoke_config("test_always_shoot", cache)   # algo.name: test_always_shoot
        assert isinstance(config.algo, AlwaysShootConfig)
        for folder, workers in (("local", 0), ("ray", 2)):
            run(algorithm, config, tmp_path / folder, Options(workers=workers))
            got = records(tmp_path / folder)
            assert [r["trial"] for r in got] == list(range(TRIALS))
            assert all(r["actions"]["dribble_shoot"] == r["steps"] > 0 for r in got)
        assert records(tmp_path / "local") == records(tmp_path / "ray")
        assert mas.load(tmp_path / "ray" / "tables.mas")["gate"]["kind"] == "AlwaysShoot"
        out = algorithm.evaluate(config, tmp_path / "ray", trials=2, epsilon=0.0, restrict={}, seed=1)
        assert np.all([t["actions"]["dribble_shoot"] == t["steps"] for t in out["trials"]])
    finally:
        registry.unregister("test_always_shoot")
