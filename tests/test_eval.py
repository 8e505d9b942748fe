"""``mas eval``: JSON last line, module restriction, bad restrictions, every game's runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from trainers.cli import main
from trainers.evaluate import evaluate_run, parse_restrict

ROOT = Path(__file__).resolve().parents[1]
DUEL = str(ROOT / "configs" / "duel1v1.yaml")
# Short duel: both learners may assign their second module early.
FAST = ["trials=60", "logging.tensorboard=false", "algo.learners.passer_0.min_experience=40",
        "algo.learners.interceptor_0.min_experience=40"]


def run_main(argv, capsys):
    try:
        main(argv)
        code = 0
    except SystemExit as exit_:
        code = exit_.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def duel_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("eval") / "duel"
    argv = ["train", DUEL, "--run-dir", str(run), "--workers", "0"]
    for o in FAST:
        argv += ["--set", o]
    main(argv)
    return run


def test_eval_prints_rates_json_last(duel_run, capsys):
    code, out, _ = run_main(["eval", str(duel_run), "--trials", "15"], capsys)
    assert code == 0
    last = json.loads(out.strip().splitlines()[-1])
    assert set(last) == {"success", "failure", "draw", "trials"} and last["trials"] == 15
    assert last["success"] + last["failure"] + last["draw"] == pytest.approx(1.0)
    assert "passer_0 selected module vs opponent" in out and "interceptor_0 selected module vs opponent" in out


def test_eval_is_deterministic_and_does_not_learn(duel_run):
    before = (duel_run / "tables.mas").read_bytes()
    a = evaluate_run(duel_run, trials=8, seed=3)
    b = evaluate_run(duel_run, trials=8, seed=3)
    assert [t["outcome"] for t in a["per_trial"]] == [t["outcome"] for t in b["per_trial"]]
    assert (duel_run / "tables.mas").read_bytes() == before


def test_restriction_is_honoured(duel_run):
    n = evaluate_run(duel_run, trials=1)["n_modules"]
    assert n == {"passer_0": 2, "interceptor_0": 2}  # FAST lets both assign their second module
    for agent in ("passer_0", "interceptor_0"):
        for k in range(n[agent]):
            res = evaluate_run(duel_run, trials=10, restrict={agent: [k]})
            for t in res["per_trial"]:
                steps = t["learners"][agent]["module_steps"]
                assert t["learners"][agent]["module"] == k
                assert all(c == 0 for j, c in enumerate(steps) if j != k), steps
            assert set(res["modules"][agent]) == {str(k)}


@pytest.mark.parametrize("restrict, named", [
    ("goalie_0=0", "goalie_0"),
    ("passer_0=7", "module 7"),
    ("passer_0", "passer_0"),
    ("passer_0=a", "passer_0=a"),
])
def test_bad_restrict_exits_2_naming_it(duel_run, capsys, restrict, named):
    code, out, err = run_main(["eval", str(duel_run), "--trials", "2", "--restrict", restrict], capsys)
    assert code == 2 and err.startswith("error: ") and named in err and out == ""


def test_eval_of_a_random_run(tmp_path, capsys):
    main(["train", str(ROOT / "configs" / "pass3on1_random.yaml"), "--run-dir", str(tmp_path / "r"),
          "--set", "trials=2", "--set", "logging.tensorboard=false"])
    code, out, _ = run_main(["eval", str(tmp_path / "r"), "--trials", "3"], capsys)
    last = json.loads(out.strip().splitlines()[-1])
    assert code == 0 and last["trials"] == 3 and sum(last[k] for k in ("success", "failure", "draw")) == pytest.approx(1)
    code, _, err = run_main(["eval", str(tmp_path / "r"), "--restrict", "passer_0=0"], capsys)
    assert code == 2 and "passer_0" in err


def test_eval_of_a_non_run_folder_exits_2(tmp_path, capsys):
    code, _, err = run_main(["eval", str(tmp_path)], capsys)
    assert code == 2 and "config.yaml" in err


def test_parse_restrict():
    assert parse_restrict(["passer_0=1,0,1", "interceptor_0=0"]) == {"passer_0": [0, 1], "interceptor_0": [0]}
