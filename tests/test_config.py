"""The config schema, the YAML loader, ``--set`` overrides and the algorithm registry."""

from __future__ import annotations

from pathlib import Path
from typing import Literal, get_args

import pytest
from pydantic import Field

from trainers import registry
from trainers.algorithms.random_policy import RandomAlgorithm
from trainers.config import dump_config, load_config, validate_config
from trainers.errors import ConfigError
from trainers.schema import AlgoConfig, ExperimentConfig
from trainers.games import GAME_MODULES, GameName

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
PASS = CONFIGS / "pass3on1_random.yaml"


def error_of(path=PASS, overrides=()) -> str:
    with pytest.raises(ConfigError) as info:
        load_config(path, list(overrides))
    return str(info.value)


@pytest.mark.parametrize("name", ["pass3on1_random.yaml", "offense5on4_random.yaml"])
def test_shipped_configs_load(name):
    config = load_config(CONFIGS / name)
    assert isinstance(config, ExperimentConfig)
    assert config.algo.name == "random" and config.trials == 100 and config.seed == 0
    assert config.game.name == name.split("_")[0] + "_v1"   # the configs play the calibrated games


def test_overrides_are_parsed_as_yaml_and_may_add_defaulted_sections(tmp_path):
    bare = tmp_path / "bare.yaml"
    bare.write_text("experiment: x\nseed: 1\ntrials: 5\ngame: {name: pass3on1}\nalgo: {name: random}\n")
    config = load_config(bare, ["trials=10", "logging.root=/somewhere", "logging.tensorboard=false",
                                "game.options.noise=0.5"])
    assert config.trials == 10 and isinstance(config.trials, int)
    assert config.logging.root == "/somewhere" and config.logging.tensorboard is False
    assert config.game.options == {"noise": 0.5}
    assert load_config(bare).logging.log_every == 1


@pytest.mark.parametrize("override, message", [
    ("game.optionz=1", "game.optionz: unknown key"),
    ("bogus=1", "bogus: unknown key"),
    ("logging.colour=red", "logging.colour: unknown key"),
    ("algo.lr=0.1", "algo.lr: unknown key"),
    ("trials=abc", "trials: Input should be a valid integer"),
    ("trials=0", "trials: Input should be greater than 0"),
    ("seed=1.5", "seed: Input should be a valid integer"),
    ("logging.log_every=[1]", "logging.log_every: Input should be a valid integer"),
    ("game.name=soccer", "game.name: Input should be 'pass3on1_v0', 'pass3on1_v1', 'offense5on4_v0', "
                         "'offense5on4_v1', 'pass3on1' or 'offense5on4'"),
    ("algo.name=nope", "algo.name: unknown algorithm 'nope' (registered: "),
    ("experiment=a/b", "experiment: String should match pattern"),
    ("trials.sub=1", "trials: is not a mapping"),
])
def test_bad_key_or_value_names_the_key(override, message):
    assert error_of(overrides=[override]).startswith(message)


def test_learner_settings_that_contradict_each_other_are_named():
    message = error_of(CONFIGS / "pass3on1_multi_schedule.yaml", ["algo.learners.passer_0.patience_window=3"])
    assert message.startswith("algo.learners.passer_0: Value error, patience_window (3) must be >= patience (25)")
    message = error_of(CONFIGS / "pass3on1_multi_schedule.yaml", ["algo.learners.passer_0.selection=soft"])
    assert message.startswith("algo.learners.passer_0: Value error, learn_by 'episode' needs selection 'hard'")
    message = error_of(CONFIGS / "pass3on1_multi_schedule.yaml", ["algo.learners.passer_0.learn_by=trial"])
    assert message.startswith("algo.learners.passer_0.learn_by: Input should be 'step' or 'episode'")
    message = error_of(CONFIGS / "pass3on1_multi_schedule.yaml", ["algo.learners.passer_0.act_on=best"])
    assert message.startswith("algo.learners.passer_0.act_on: Input should be 'selected' or 'mixture'")


def test_unknown_key_in_the_file_is_named(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(PASS.read_text().replace("trials: 100", "trials: 100\ntrails: 3"))
    assert error_of(path) == "trails: unknown key"


def test_missing_required_key(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("experiment: x\ntrials: 5\ngame: {name: pass3on1}\nalgo: {}\n")
    message = error_of(path)
    assert "seed: required key missing" in message and "algo.name: missing" in message


@pytest.mark.parametrize("text, message", [
    ("seed: [1, 2\n", "invalid YAML"),
    ("- 1\n- 2\n", "the top level must be a mapping"),
    ("", "the top level must be a mapping"),
])
def test_bad_file(tmp_path, text, message):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    assert message in error_of(path)


def test_missing_file(tmp_path):
    assert error_of(tmp_path / "nope.yaml").endswith("nope.yaml: config file not found")


@pytest.mark.parametrize("override", ["trials", "=3", "a..b=1", "trials=[1"])
def test_malformed_override(override):
    error_of(overrides=[override])


def test_dumped_config_loads_back_equal(tmp_path):
    config = load_config(PASS, ["trials=7", "game.options.noise=0.1"])
    path = tmp_path / "resolved.yaml"
    path.write_text(dump_config(config))
    assert load_config(path) == config


def test_game_names_match_the_env_modules():
    assert set(GAME_MODULES) == set(get_args(GameName)) == {
        "pass3on1", "offense5on4", "pass3on1_v0", "pass3on1_v1", "offense5on4_v0", "offense5on4_v1"}
    assert GAME_MODULES["pass3on1"] == GAME_MODULES["pass3on1_v0"] == "envs.pass3on1_v0"
    assert GAME_MODULES["offense5on4"] == GAME_MODULES["offense5on4_v0"] == "envs.offense5on4_v0"
    assert GAME_MODULES["pass3on1_v1"] == "envs.pass3on1_v1"


class ToyConfig(AlgoConfig):
    name: Literal["toy"] = "toy"
    lr: float = Field(0.1, gt=0, description="step size")


class Toy(RandomAlgorithm):
    name = "toy"
    config = ToyConfig


def test_registering_an_algorithm_adds_it_to_the_schema(monkeypatch):
    monkeypatch.setattr(registry, "_ALGOS", dict(registry._ALGOS))
    registry.register(Toy())
    assert "toy" in registry.algo_names() and "random" in registry.algo_names()
    config = load_config(PASS, ["algo.name=toy", "algo.lr=0.5"])
    assert isinstance(config.algo, ToyConfig) and config.algo.lr == 0.5
    assert error_of(overrides=["algo.name=toy", "algo.lr=-1"]).startswith("algo.lr: Input should be greater")
    assert error_of(overrides=["algo.lr=0.5"]).startswith("algo.lr: unknown key")  # still random
    with pytest.raises(ValueError, match="already registered"):
        registry.register(Toy())   # another algorithm of the same name
    with pytest.raises(ValueError, match="must default to 'other'"):
        registry.register(type("Other", (Toy,), {"name": "other"})())
    registry.unregister("toy")
    assert "toy" not in registry.algo_names()
    assert error_of(overrides=["algo.name=toy"]).startswith("algo.name: unknown algorithm 'toy'")


def test_validate_config_accepts_a_plain_dict():
    data = {"experiment": "x", "seed": 0, "trials": 1, "game": {"name": "offense5on4"},
            "algo": {"name": "random"}}
    assert validate_config(data).game.options == {}


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_config_plays_v1_and_v0_stays_reachable(path):
    import envs

    config = load_config(path)
    assert config.game.name.endswith("_v1")
    old = load_config(path, [f"game.name={envs.family(config.game.name)}_v0"])
    assert old.game.name.endswith("_v0") and old.algo == config.algo
