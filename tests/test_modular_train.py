"""``mas train`` with the modular algorithm end to end: per-learner metrics, TensorBoard tags, tables.mas."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mas
from trainers.cli import main

ROOT = Path(__file__).resolve().parents[1]
FIG7 = str(ROOT / "configs" / "pass3on1_multi_schedule.yaml")
TRIALS = 60


@pytest.fixture(scope="module")
def fig7_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("modular") / "run"
    main(["train", FIG7, "--run-dir", str(run), "--workers", "0", "--set", f"trials={TRIALS}", "--set", "game.options.schedule_stage=20",
          "--set", "algo.learners.passer_0.min_experience=100"])
    return run


def test_metrics_have_per_learner_fields(fig7_run):
    records = [json.loads(line) for line in (fig7_run / "metrics.jsonl").read_text().splitlines()]
    assert [r["trial"] for r in records] == list(range(TRIALS))
    sides = [r["side"] for r in records]
    assert set(sides[:20]) == {"right"} and set(sides[20:40]) == {"left"}  # the schedule, shortened
    for r in records:
        p = r["passer_0"]
        assert 1 <= p["n_modules"] <= 4 and 0 <= p["module"] < p["n_modules"]
        assert len(p["reliability"]) == len(p["module_steps"]) == p["n_modules"]
        assert all(0.0 <= x <= 1.0 for x in p["reliability"])
        assert sum(p["module_steps"]) >= 1
        assert p["prediction_error"] is None or 0.0 <= p["prediction_error"] <= 1.0


def test_tensorboard_tags_flatten_learner_fields(fig7_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(fig7_run))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"train/success_rate_50", "train/passer_0/module", "train/passer_0/n_modules",
            "train/passer_0/reliability/0", "train/passer_0/module_steps/0", "train/passer_0/prediction_error",
            "perf/learner_fraction"} <= tags


def test_tables_saved_and_loadable(fig7_run):
    snap = mas.load(fig7_run / "tables.mas")
    assert snap["trials"] == TRIALS
    agent = mas.ModularAgent.from_snapshot(snap["learners"]["passer_0"])
    assert agent.n_actions == 27 and agent.n_modules >= 1


@pytest.mark.parametrize("name", ["pass3on1_multi_schedule", "pass3on1_mono_schedule", "pass3on1_multi_noschedule",
                                  "pass3on1_mono_noschedule", "duel1v1"])
def test_shipped_configs_validate(name):
    from trainers.config import load_config
    from trainers.registry import get_algo

    config = load_config(ROOT / "configs" / f"{name}.yaml")
    get_algo("modular").check(config)
    if name.startswith("pass3on1"):
        assert config.trials >= 750 and config.game.options["passer_actions"] == "primitive"
        assert config.algo.learners["passer_0"].max_modules == (1 if "mono" in name else 2)
        assert config.game.options["interceptor"] == ("schedule" if "_schedule" in name else "random")
    else:
        assert config.trials == 1500 and config.game.options["interceptor"] == "learning"
        assert {n: c.max_modules for n, c in config.algo.learners.items()} == {"passer_0": 2, "interceptor_0": 2}


def test_fig7_multi_schedule_assigns_its_second_module_at_the_side_switch():
    """The shipped Fig. 7 learner against the real schedule (side switch after trial 250): the second
    module comes with the switch, not while the first still explores. Seeds 8-11 assigned it at trials
    145-184 with the earlier run-length rule (10 unexplained in a row), at 251-252 with the configs'
    25 of the last 50; one seed may go astray (seeds are chaotic), not the majority."""
    from trainers.config import load_config
    from trainers.games import make_env
    from trainers.algorithms.modular.team import TabularTeam
    from trainers.seeding import episode_seed

    on_time = 0
    for seed in (8, 9, 10, 11):
        config = load_config(FIG7, [f"seed={seed}"])
        env = make_env(config.game)
        team = TabularTeam(env, config.algo.learners, config.seed)
        agent = team.agents["passer_0"]
        trial = 0
        while agent.n_modules == 1 and trial < 262:
            team.play_episode(env, episode_seed(seed, trial), options={"trial": trial})
            trial += 1
        env.close()
        on_time += agent.n_modules == 2 and 250 <= trial - 1 <= 261
    assert on_time >= 3


def _duel_team():
    from trainers.config import load_config
    from trainers.games import make_env
    from trainers.algorithms.modular.team import TabularTeam

    config = load_config(ROOT / "configs" / "duel1v1.yaml")
    env = make_env(config.game)
    return env, TabularTeam(env, config.algo.learners, config.seed)


def _episodes(env, team, trials, between=None):
    from trainers.seeding import episode_seed

    out = []
    for k in range(trials):
        stats = team.play_episode(env, episode_seed(0, k), options={"trial": k})
        out.append((stats.outcome, stats.steps, stats.actions, stats.agents))
        if between is not None:
            between(k)
    return out


def test_team_generator_is_the_same_stream_however_it_is_held():
    """A generator the team alone holds is copied in once and brought up to date only when asked for;
    one handed out or in is kept up to date after every episode. Either way the draws are the same
    stream, and a caller's draws between episodes come before the next episode's."""
    import numpy as np

    env, private = _duel_team()
    want = _episodes(env, private, 12)
    want_state = private.rng_state()
    _, checked = _duel_team()                    # state asked for (a checkpoint) and set back each episode
    assert _episodes(env, checked, 12, lambda k: checked.set_rng_state(checked.rng_state())) == want
    assert checked.rng_state() == want_state
    _, held = _duel_team()
    mine = np.random.default_rng(np.random.SeedSequence((0, 0x7AB)))   # the team's own seeding
    held.rng = mine
    seen = []
    assert _episodes(env, held, 12, lambda k: seen.append(mine.bit_generator.state)) == want
    assert seen[-1] == want_state                # the caller's generator was advanced, episode by episode
    assert len({repr(s) for s in seen}) == 12

    def draw_then_set(team):                     # a caller's draw between episodes, two ways
        def between(k):
            if k % 3 == 0:
                g = np.random.default_rng()
                g.bit_generator.state = team.rng_state()
                g.random()
                team.set_rng_state(g.bit_generator.state)
        return between
    _, by_state = _duel_team()
    by_state_run = _episodes(env, by_state, 12, draw_then_set(by_state))
    _, by_draw = _duel_team()
    assert _episodes(env, by_draw, 12, lambda k: by_draw.rng.random() if k % 3 == 0 else None) == by_state_run
    assert by_draw.rng_state() == by_state.rng_state() != want_state
    _, by_caller = _duel_team()                  # the caller drawing from its own generator, handed in
    theirs = np.random.default_rng(np.random.SeedSequence((0, 0x7AB)))
    by_caller.rng = theirs
    assert _episodes(env, by_caller, 12, lambda k: theirs.random() if k % 3 == 0 else None) == by_state_run
    assert by_state_run != want                  # (the draws did change the episodes)
