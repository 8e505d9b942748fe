"""`mas study`: lists the investigations of studies/ with their first docstring line, runs one, refuses an
unknown one with exit 2; and the studies' own parts on hand-made inputs."""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest

from trainers.cli import main

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def _study_module(name: str):
    """A module of studies/ (a study or its helper), imported as the studies import each other."""
    return importlib.import_module(f"studies.{name}")


def test_study_lists_studies_with_their_first_docstring_line(capsys):
    main(["study"])
    listing = capsys.readouterr().out
    rows = dict(line.split(None, 1) for line in listing.splitlines())
    assert set(rows) == {"gate_bounds", "gate_oracle", "side_bounds", "duel_bounds"}
    assert set(rows) == {p.stem for p in STUDIES.glob("[!_]*.py")}       # helpers (_gate_tables ...) not listed
    for name, line in rows.items():
        doc = _study_module(name).__doc__
        assert line == doc.splitlines()[0]


def test_unknown_study_exits_2_naming_it(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "no_such_study"])
    assert exc.value.code == 2
    assert "no_such_study" in capsys.readouterr().err


def test_gate_bounds_tables_see_what_only_the_receiver_values_tell(tmp_path):
    """``table_bounds`` (gate_bounds --analyze): when receiver 1's value alone tells whether to pass to it
    or to shoot, the best 512-state table scores every episode and the 32-state one (without the
    receivers' values, Fig. 15) only the larger half."""
    tables = _study_module("_gate_tables")
    n, shoot = 400, tables.SHOOT
    told = np.arange(n) % 4 == 0                       # a quarter of the episodes: pass to receiver 1
    V0 = np.zeros((n, 9))
    V0[told, 5] = 0.5                                   # receiver 1's value bit set exactly then
    success = np.zeros((n, 5, 5), dtype=np.int8)
    success[told, 0, :] = 1
    success[~told, shoot, :] = 1
    path = tmp_path / "trees.npz"
    np.savez(path, success=success, V0=V0, V1=np.full((n, 5, 9), np.nan))
    th = [0.7] * 4 + [0.2] + [0.1] * 4
    full = tables.table_bounds(path, th)
    without = tables.table_bounds(path, th, n_values=5)
    assert full["bits table, 1 decision (fit)"] == 1.0
    assert full["bits table, 1 decision (held-out)"] == 1.0
    assert without["bits table, 1 decision (fit)"] == 0.75
    assert without["distinct s0 states"] == 1 and full["distinct s0 states"] == 2


def test_side_bounds_block_rates_and_run(capsys):
    """Success shares per block, the last block shorter; and a tiny run through ``mas study``."""
    side_bounds = _study_module("side_bounds")
    outs = ["success", "failure", "success", "draw", "success"]
    assert side_bounds.block_rates(outs, 2) == [0.5, 0.5, 1.0]
    assert side_bounds.block_rates(outs, 5) == [0.6]
    main(["study", "side_bounds", "--trials", "5", "--seeds", "1", "--block", "3", "--workers", "1"])
    out = capsys.readouterr().out
    for label in ("right", "left", "both"):
        assert f"  {label} " in out
    assert "1-3" in out and "4-5" in out


def test_gate_oracle_separability_on_hand_made_trials():
    """Keys (s, a, s') only one side had count as telling; within a shared key, tau's AUC between the sides."""
    separability = _study_module("gate_oracle").separability
    sides = ["right", "right", "left", "left", "right"]
    trials = [[(0, 1, 2, 0.1), (5, 0, 6, 0.3)], [(0, 1, 2, 0.2)], [(0, 1, 2, 0.4), (7, 0, 6, 0.3)],
              [(0, 1, 2, 0.5)], [(3, 1, 2, 0.1)]]
    alone, auc = separability(sides, trials, 0)
    assert alone == 0.2                                         # key (3, 1, 2): the fifth trial's alone
    assert auc == 1.0                                           # in (0, 1, 2) every right tau is below every left
    alone, auc = separability(sides, trials, 1)
    assert alone == 1.0 and np.isnan(auc)                       # (5, 0, 6) and (7, 0, 6): one side each
    assert np.isnan(separability(sides, trials, 2)[0])          # no trial has a third transition


# A stage of 15 trials in which seed 1 assigns its second module to the left side before stage 3 (on v0,
# the game the study's findings in docs/studies.md were measured on).
ORACLE_TINY = ["game.name=pass3on1_v0", "trials=45", "game.options.schedule_stage=15", "algo.learners.passer_0.min_experience=200",
               "algo.learners.passer_0.spawn_lock=60"]


def test_gate_oracle_replays_the_plain_stage_3_and_its_oracles_do_what_they_say(tmp_path, capsys):
    """The ``gate`` mode, played from the end-of-stage-2 snapshot, is the plain run's stage 3; the learning
    oracle assigns every trial to the side's own module, the acting oracle restricts the gate to it; the
    timeline's Python replay equals the compiled one (``run_seed`` raises otherwise), and so does a passer
    told the side only after the last decision of every trial."""
    from trainers.reproduce.common import outcomes, train_one

    gate_oracle = _study_module("gate_oracle")
    out = gate_oracle.run_seed(1, True, ORACLE_TINY, reveal_at=(2, 1000))
    assert out["modules"] == 2 and out["separate"]
    assert out["reveal@1000"] == out["gate"]                  # told too late to matter: the gate's own play
    assert out["reveal@2"] != out["gate"]                     # told at the second decision: another play
    plain = train_one(str(gate_oracle.CONFIG), [*ORACLE_TINY, "logging.tensorboard=false"], 1, str(tmp_path / "run"))
    assert out["gate"] == [o == "success" for o in outcomes(plain)[30:]]
    own, sides = out["own"], out["sides"]
    assert set(own.values()) == {0, 1} and set(sides) == {"right", "left"}
    for mode in ("learning", "both"):
        assert out[f"{mode}_assigned"] == [own[side] for side in sides]
    assert out["acting_selected"] == [own[side] for side in sides]      # the gate, restricted, never left it
    assert len(out["decisions"]) == 15 and all(0.0 <= w <= 1.0 for d in out["decisions"] for w, _ in d)
    assert all(d[0][0] == 0.5 for d in out["decisions"])   # each trial starts with an empty window: no evidence
    # a decision opens the trial and follows each transition but the last, which ends it
    assert [len(t) for t in out["transitions"]] == [len(d) for d in out["decisions"]]
    main(["study", "gate_oracle", "--seeds", "2", "--workers", "1", "--timeline", "--reveal-at", "3",
          *(arg for kv in ORACLE_TINY for arg in ("--set", kv))])
    text = capsys.readouterr().out
    for label in ("gate", "learning", "acting", "both", "reveal@3", "decision  1:", "transition 1: one side only"):
        assert label in text


def test_gate_bounds_learned_gate_sees_what_its_inputs_tell():
    """``learned_bounds`` (gate_bounds --analyze): when a continuous input at decision 0 tells shoot from
    pass and one at decision 1 tells the receiver whether to shoot, a gate learned over them scores
    nearly every held-out episode in two decisions and about 3/4 in one; over constant inputs it can
    only take the better behaviour on average (shoot: exactly the half that shooting scores)."""
    tables = _study_module("_gate_tables")
    n, shoot = 800, tables.SHOOT
    rng = np.random.default_rng(3)
    x = rng.permutation(np.arange(n) / n)               # decision 0: shoot scores where x >= 0.5
    y = rng.uniform(size=n)                             # decision 1 after passing to receiver 1
    success = np.zeros((n, 5, 5), dtype=np.int8)
    success[x >= 0.5, shoot, :] = 1
    passed = x < 0.5
    success[passed, 0, shoot] = y[passed] < 0.5          # receiver 1 scores by shooting where y < 0.5,
    success[passed, 0, 1] = y[passed] >= 0.5             # by passing on to receiver 2 elsewhere
    X0 = x[:, None]
    X1 = np.full((n, 5, 1), np.nan)                      # every other first behaviour ends the episode
    X1[:, 0, 0] = y
    told = tables.learned_bounds(success, X0, X1)
    assert 0.70 <= told["1 decision then shoot (held-out)"] <= 0.80
    assert told["2 decisions then shoot (held-out)"] >= 0.95
    blind = tables.learned_bounds(success, np.zeros((n, 1)), np.where(np.isnan(X1), np.nan, 0.0))
    assert blind["1 decision then shoot (held-out)"] == 0.5
    assert blind["2 decisions then shoot (held-out)"] == 0.5


def test_gate_bounds_world_view_is_the_scene_in_the_passers_frame():
    """``world_view`` (gate_bounds --collect, ``_gate_replay``): every body's heading, position, velocity and turn rate relative
    to the passer, in its frame; receivers in the passer's receiver order, defenders nearest first."""
    import math
    from envs import offense5on4_v0
    replay = _study_module("_gate_replay")
    reach = 0.25 + 0.11 + 0.01                                  # where a held ball sits
    passer = (-4.0, 0.0, math.pi / 2)                          # facing +y
    mates = [(-1.0, 3.0, math.pi), (-6.0, 4.0, 0.0), (-6.0, -4.0, 0.0), (-1.0, -3.0, math.pi)]
    defence = [(7.0, 5.0, math.pi), (2.0, -5.0, math.pi), (5.0, 5.5, math.pi), (5.0, -5.5, math.pi)]
    env = offense5on4_v0.parallel_env()
    _, infos = env.reset(seed=0, options={"scene": {"offense": [passer, *mates], "defense": defence,
                                                     "ball": (-4.0, reach)}})
    assert infos["offense_0"]["passer"]
    w = replay.world_view(env, infos, "offense_0")
    rows = w[:60].reshape(10, 6)

    def relative(x, y, th):                                     # a field pose seen from the passer
        dx, dy = x - passer[0], y - passer[1]
        return [(th - passer[2] + math.pi) % (2 * math.pi) - math.pi, dy, -dx]

    np.testing.assert_allclose(rows[0], 0, atol=1e-9)
    for k, name in enumerate(infos["offense_0"]["receivers"]):
        np.testing.assert_allclose(rows[1 + k, :3], relative(*mates[int(name[-1]) - 1]), atol=1e-6)
    for k, pose in enumerate(sorted(defence, key=lambda p: math.dist(p[:2], passer[:2]))):
        np.testing.assert_allclose(rows[5 + k, :3], relative(*pose), atol=1e-6)
    np.testing.assert_allclose(rows[9, 1:3], [reach, 0.0], atol=1e-6)
    np.testing.assert_allclose(rows[:, 3:], 0, atol=1e-9)        # nothing moves before the first step
    np.testing.assert_allclose(w[60:], passer, atol=1e-9)
    env.close()
