"""``mas train`` end to end, its exit-2 error path, the other subcommands, the rollout loop and logger."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gymnasium import spaces

from trainers.cli import main
from trainers.config import load_config
from trainers.rollout import RandomPolicy, run_episode
from trainers.run_dir import MetricsLogger

ROOT = Path(__file__).resolve().parents[1]
PASS = str(ROOT / "configs" / "pass3on1_random.yaml")
OUTCOMES = {"success", "failure", "draw"}


def run_main(argv, capsys) -> tuple[int, str]:
    """``main(argv)`` in process: (exit code, stderr)."""
    try:
        main(argv)
        code = 0
    except SystemExit as exit_:
        code = exit_.code
    return code, capsys.readouterr().err


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("overrides, named", [
    (["game.optionz=1"], "game.optionz: unknown key"),
    (["trials=abc"], "trials: Input should be a valid integer"),
    (["game.options.no_such_option=1"], "no_such_option"),
])
def test_config_error_exits_2_before_any_run_folder(in_tmp, capsys, overrides, named):
    argv = ["train", PASS, "--run-dir", str(in_tmp / "run")]
    for override in overrides:
        argv += ["--set", override]
    code, err = run_main(argv, capsys)
    assert code == 2
    assert err.startswith("error: ") and named in err
    assert list(in_tmp.iterdir()) == []  # neither --run-dir nor runs/ was made
    code, err = run_main(argv[:2] + argv[4:], capsys)  # default folder under logging.root
    assert code == 2 and named in err and list(in_tmp.iterdir()) == []


def test_missing_config_file_exits_2(in_tmp, capsys):
    code, err = run_main(["train", "nope.yaml"], capsys)
    assert code == 2 and "nope.yaml: config file not found" in err and list(in_tmp.iterdir()) == []


def test_non_empty_run_dir_is_refused(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    code, err = run_main(["train", PASS, "--run-dir", str(tmp_path)], capsys)
    assert code == 2 and "--run-dir" in err and sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_console_exit_status_is_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "trainers.cli", "train", PASS, "--set", "trails=3"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == "error: trails: unknown key"
    assert list(tmp_path.iterdir()) == []


# Macro actions for both players, so that random actions decide how an episode goes.
ACTION_SENSITIVE = ["trials=3", "game.options.passer_actions=macro", "game.options.interceptor=learning"]


def train(run_dir: Path, *overrides: str) -> list[dict]:
    argv = ["train", PASS, "--run-dir", str(run_dir)]
    for override in ACTION_SENSITIVE + list(overrides):
        argv += ["--set", override]
    main(argv)
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def without_wall(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("train")
    return {name: (base / name, train(base / name, f"seed={seed}"))
            for name, seed in [("a", 0), ("b", 0), ("c", 1)]}


def test_train_writes_config_metrics_and_events(runs):
    run_dir, records = runs["a"]
    assert load_config(run_dir / "config.yaml") == load_config(PASS, ACTION_SENSITIVE)
    assert [r["trial"] for r in records] == [0, 1, 2]
    for r in records:
        assert r["outcome"] in OUTCOMES and isinstance(r["passes"], int) and r["passes"] >= 0
        assert r["frames"] >= r["steps"] > 0
    events = list(run_dir.glob("events.out.tfevents.*"))
    assert events
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"train/success_rate_50", "train/passes", "train/frames", "perf/episodes_per_s"} <= tags
    rates = [e.value for e in acc.Scalars("train/success_rate_50")]
    successes = np.cumsum([r["outcome"] == "success" for r in records])
    assert rates == pytest.approx(successes / np.arange(1, 4))


def test_same_seed_same_metrics_other_seed_differs(runs):
    assert without_wall(runs["a"][1]) == without_wall(runs["b"][1])
    assert without_wall(runs["a"][1]) != without_wall(runs["c"][1])


# --- the rollout loop and the logger, on a tiny fake game ---------------------------------------

class CountdownEnv:
    """Two agents; ends after `length` steps; agent b may only pick action 2 (action mask)."""

    possible_agents = ["a_0", "b_0"]

    def __init__(self, length=4, outcome="success"):
        self.length, self.outcome, self.agents = length, outcome, []
        self._spaces = {a: spaces.Discrete(3) for a in self.possible_agents}

    def close(self):
        pass

    def action_space(self, agent):
        return self._spaces[agent]

    def reset(self, seed=None, options=None):
        self.agents, self.t, self.log = list(self.possible_agents), 0, []
        return {a: 0 for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        assert set(actions) == set(self.agents)
        self.log.append(actions)
        self.t += 1
        done = self.t >= self.length
        info = {"frames": 10, "passes": self.t}
        if done:
            info["outcome"] = self.outcome
        infos = {a: dict(info) for a in self.agents}
        infos["b_0"]["action_mask"] = np.array([0, 0, 1], np.int8)
        out = ({a: self.t for a in self.agents}, {a: 1.0 for a in self.agents},
               {a: done for a in self.agents}, {a: False for a in self.agents}, infos)
        if done:
            self.agents = []
        return out


def test_run_episode_sums_frames_and_reads_outcome():
    env = CountdownEnv(length=4, outcome="draw")
    result = run_episode(env, RandomPolicy(env, seed=3, episode=0), seed=3)
    assert (result.outcome, result.passes, result.frames, result.steps) == ("draw", 4, 40, 4)
    assert result.returns == {"a_0": 4.0, "b_0": 4.0}
    assert all(step["b_0"] == 2 for step in env.log[1:])  # masked after the first step


def test_random_policy_is_seeded():
    def actions(seed, episode):
        env = CountdownEnv(length=30)
        run_episode(env, RandomPolicy(env, seed, episode), seed=seed)
        return [step["a_0"] for step in env.log]

    assert actions(0, 0) == actions(0, 0)
    assert actions(0, 0) != actions(0, 1) and actions(0, 0) != actions(1, 0)


def test_episode_without_outcome_raises():
    env = CountdownEnv(outcome=None)
    with pytest.raises(RuntimeError, match="outcome"):
        run_episode(env, RandomPolicy(env, 0, 0), seed=0)


def test_logger_appends_and_flushes_each_record(tmp_path):
    with MetricsLogger(tmp_path, tensorboard=False) as logger:
        for k in range(60):
            logger.write({"trial": k, "outcome": "success" if k >= 30 else "failure", "passes": np.int64(1)})
            assert len((tmp_path / "metrics.jsonl").read_text().splitlines()) == k + 1
        assert logger.recent_rate("success") == pytest.approx(30 / 50)
        for bad in [{"trial": 60, "outcome": "win", "passes": 0}, {"trial": -1, "outcome": "draw", "passes": 0},
                    {"trial": 60, "outcome": "draw"}]:
            with pytest.raises(ValueError):
                logger.write(bad)
        with pytest.raises(ValueError, match="must start with"):
            logger.scalar("success", 1.0, 0)


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "configs").glob("*_random.yaml")))
def test_every_random_config_trains(tmp_path, name):
    main(["train", str(ROOT / "configs" / name), "--run-dir", str(tmp_path), "--set", "trials=2",
          "--set", "logging.tensorboard=false"])
    lines = (tmp_path / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["trial"] for line in lines] == [0, 1]


def test_an_algorithm_that_learns_nothing_runs_in_process_by_default(in_tmp, capsys):
    """``random`` has nothing to circulate: no Ray unless asked (the algorithm contract runs it on Ray)."""
    import ray

    code, err = run_main(["train", PASS, "--run-dir", "r", "--set", "trials=3"], capsys)
    assert code == 0 and "mas train: in-process, 0 workers" in err and not ray.is_initialized()
    assert len((in_tmp / "r" / "metrics.jsonl").read_text().splitlines()) == 3


def test_plain_train_of_a_learning_algorithm_runs_on_an_embedded_local_ray(tmp_path, capsys):
    """No --workers / --address: the README's default, a local Ray with one worker per core of this machine."""
    import os

    import ray

    assert not ray.is_initialized()
    fig7 = str(ROOT / "configs" / "pass3on1_multi_schedule.yaml")
    main(["train", fig7, "--run-dir", str(tmp_path / "run"), "--batch", "2", "--set", "trials=4",
          "--set", "logging.tensorboard=false"])
    err = capsys.readouterr().err
    assert f"mas train: ray, {os.cpu_count()} workers" in err
    assert not ray.is_initialized()  # the run started its Ray and shut it down
    lines = (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["trial"] for line in lines] == [0, 1, 2, 3]
