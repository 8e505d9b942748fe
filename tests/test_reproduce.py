"""``mas reproduce fig7|table1`` on a tiny budget: results.json schema, PNG, markdown, run folders."""

from __future__ import annotations

import json

import pytest

from trainers.cli import main
from trainers.reproduce.common import rate_curve

QUICK = ["--set", "logging.tensorboard=false", "--workers", "2"]


def test_fig7_tiny(tmp_path):
    out = tmp_path / "fig7"
    main(["reproduce", "fig7", "--out", str(out), "--seeds", "2", "--set", "trials=9",
          "--set", "game.options.schedule_stage=3", *QUICK])
    res = json.loads((out / "results.json").read_text())
    assert res["stage_boundaries"] == [3, 6] and res["trials"] == 9 and res["window"] == 50
    assert set(res["configs"]) == {"multi_schedule", "mono_schedule", "multi_noschedule", "mono_noschedule"}
    for name, data in res["configs"].items():
        assert data["config"] == f"configs/pass3on1_{name}.yaml" and data["seeds"] == [0, 1]
        assert len(data["success_rate"]) == 2 and all(len(c) == 9 for c in data["success_rate"])
        assert all(0.0 <= v <= 1.0 for c in data["success_rate"] for v in c)
        assert set(data["stages"]) == {"stage1_end", "stage2_mean", "stage2_end", "stage3_mean"}
        for seed in (0, 1):
            run = out / "runs" / f"{name}__seed{seed}"
            assert (run / "tables.mas").is_file() and len((run / "metrics.jsonl").read_text().splitlines()) == 9
        assert len(data["assigned_at"]) == 2 and (name.startswith("multi") or data["assigned_at"] == [[], []])
        sel = data["stage3_selection"]   # stage 3 = trials 7-9
        assert len(sel["per_seed"]) == 2 and 0.0 <= sel["own_share"] <= 1.0
        if name.startswith("mono"):
            assert sel["own_share"] == 1.0 and sel["specialised_seeds"] == 0 and sel["success_other"] is None
    assert isinstance(res["checks"], dict) and all(isinstance(v, bool) for v in res["checks"].values())
    assert (out / "fig7.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "fig7.md").read_text()
    assert "multi-module, with schedule" in md and "paper" in md
    # A second call reuses the finished runs (same resolved configs) and gives the same results.
    stamp = (out / "runs" / "multi_schedule__seed0" / "metrics.jsonl").stat().st_mtime_ns
    main(["reproduce", "fig7", "--out", str(out), "--seeds", "2", "--set", "trials=9",
          "--set", "game.options.schedule_stage=3", *QUICK])
    assert (out / "runs" / "multi_schedule__seed0" / "metrics.jsonl").stat().st_mtime_ns == stamp
    assert json.loads((out / "results.json").read_text())["configs"] == res["configs"]


def test_fig7_module_choice_against_the_side_on_hand_made_records():
    from trainers.reproduce.fig7 import selection_stats

    def rec(side, module, outcome):
        return {"side": side, "outcome": outcome, "passer_0": {"module": module}}

    early = [rec("right", 1, "success")] * 5          # before stage 3: not counted
    stage3 = ([rec("left", 1, "success")] * 3 + [rec("left", 0, "failure")] +
              [rec("right", 0, "success")] * 2 + [rec("right", 0, "failure"), rec("right", 1, "success")])
    st = selection_stats(early + stage3, len(early))
    assert st["own_module"] == {"left": 1, "right": 0} and st["specialised"]
    assert st["own_share"] == 6 / 8 and st["success_own"] == 5 / 6 and st["success_other"] == 0.5
    # after L L L L R R R: same side L L L, R R R (4 of 6 succeed), other side R (1 of 1)
    assert st["success_after_same"] == 4 / 6 and st["success_after_other"] == 1.0
    # one module for both sides (a tie goes to the lower index): not specialised
    st = selection_stats([rec("left", 0, "failure"), rec("left", 1, "success"), rec("right", 0, "success")], 0)
    assert st["own_module"] == {"left": 0, "right": 0} and not st["specialised"] and st["own_share"] == 2 / 3
    assert selection_stats(early, len(early)) is None and selection_stats([{"outcome": "draw"}], 0) is None


def test_fig7_assignment_trials_on_hand_made_records():
    from trainers.reproduce.fig7 import assignment_trials

    recs = [{"trial": k, "passer_0": {"n_modules": n}} for k, n in enumerate([1, 1, 2, 2, 2, 4, 4])]
    assert assignment_trials(recs) == [2, 5, 5]          # two modules assigned within trial 5
    assert assignment_trials([{"trial": 0, "outcome": "draw"}]) == []


def test_table1_tiny(tmp_path):
    out = tmp_path / "table1"
    main(["reproduce", "table1", "--out", str(out), "--seeds", "1", "--set", "trials=40", "--eval-trials", "6",
          "--set", "algo.learners.passer_0.min_experience=30", "--set", "algo.learners.interceptor_0.min_experience=30",
          *QUICK])
    res = json.loads((out / "results.json").read_text())
    assert list(res) == ["rows"] and len(res["rows"]) == 5
    expect = [([0, 1], [0]), ([0, 1], [1]), ([0], [0, 1]), ([1], [0, 1]), ([0, 1], [0, 1])]
    for row, (p, i) in zip(res["rows"], expect):
        assert list(row) == ["passer_modules", "interceptor_modules", "passer_success", "interceptor_success",
                             "draw", "trials", "seeds"]
        assert row["passer_modules"] == p and row["interceptor_modules"] == i and row["trials"] == 6
        assert row["seeds"] in (0, 1)
        if row["seeds"]:
            assert row["passer_success"] + row["interceptor_success"] + row["draw"] == pytest.approx(1.0)
    details = json.loads((out / "details.json").read_text())
    assert len(details["rows"]) == 5
    assert (out / "table1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "table1.md").read_text()
    assert "59.0" in md and "LM0, LM1" in md


def test_rate_curve_matches_the_logger_definition():
    outs = ["success"] * 3 + ["failure"] * 60
    curve = rate_curve(outs, 50)
    assert curve[:3] == [1.0, 1.0, 1.0] and curve[3] == pytest.approx(0.75)
    assert curve[52] == pytest.approx(0.0) and curve[51] == pytest.approx(1 / 50)


def test_unknown_reproduce_name_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "fig8", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2


def test_worker_invariance_tiny(tmp_path):
    """``mas reproduce workers`` on a tiny budget: one embedded Ray for all runs, 0/1/2 workers, results."""
    import ray

    from trainers.reproduce import workers as invariance

    out = tmp_path / "workers"
    overrides = ["trials=8", "game.options.schedule_stage=3", "logging.tensorboard=false"]
    res = invariance.run(out, seeds=2, overrides=overrides, worker_counts=(0, 1, 2), batch=2)
    assert not ray.is_initialized()  # it started its Ray and shut it down
    assert res["workers"] == [0, 1, 2] and res["trials"] == 8
    assert {n: (d["batch"], d["max_staleness"]) for n, d in res["runs"].items()} == {
        "0": (None, 0), "1": (2, 0), "2": (2, 2)}
    for data in res["runs"].values():
        assert len(data["success_rate"]) == 2 and all(len(c) == 8 for c in data["success_rate"])
    assert set(res["checks"]) == {f"{n}_{k}_within_noise" for n in ("1", "2")
                                  for k in ("stage1_end", "stage2_mean", "stage2_end", "stage3_mean")}
    one = [json.loads(line) for line in (out / "runs" / "workers1__seed0" / "metrics.jsonl").read_text().splitlines()]
    two = [json.loads(line) for line in (out / "runs" / "workers2__seed0" / "metrics.jsonl").read_text().splitlines()]
    assert [r["trial"] for r in two] == list(range(8))
    strip = lambda recs: [{k: v for k, v in r.items() if k != "wall_s"} for r in recs]  # noqa: E731
    assert strip(one[:2]) == strip(two[:2])  # the first batch: the same start tables and per-trial streams
    assert (out / "workers.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| 2 | 2 | 2 |" in (out / "workers.md").read_text()


def test_worker_invariance_tolerance():
    from trainers.reproduce.workers import tolerance

    assert tolerance(0.0, 0.0, 3) == 0.05                      # at least 5 points
    assert abs(tolerance(0.3, 0.4, 4) - 0.5) < 1e-12           # 2 * sqrt((0.09 + 0.16) / 4)


def test_neural_game_version_that_is_not_registered_is_refused_in_one_line(tmp_path, capsys):
    from trainers.errors import ConfigError
    from trainers.reproduce.neural import game_name

    with pytest.raises(ConfigError) as err:
        game_name(2)                                  # no offense5on4_v2
    line = str(err.value)
    assert len(line.splitlines()) == 1
    assert "offense5on4_v2" in line and "available games: " in line and "offense5on4" in line
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "neural", "--out", str(tmp_path / "x"), "--game-version", "2"])
    assert exc.value.code == 2 and "--game-version" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_neural_ratio_of_trials_to_the_same_success():
    from trainers.reproduce.compare import trials_to
    from trainers.reproduce.neural import ratio

    assert trials_to([1.0, 0.5, 0.1, 0.3], 0.2) == 1 and trials_to([1.0, 0.5, 0.1, 0.3], 0.2, window=3) == 4
    assert trials_to([1.0, 0.5, 0.1, 0.1], 0.2, window=3) is None

    values = {"final_train_success": 0.2, "curve_mean": [0.1] * 99 + [0.2] * 101, "trials": 200}
    raw = {"curve_mean": [0.1] * 1499 + [0.19] * 501, "trials": 2000}
    r = ratio({"values": values, "raw": raw}, window=50)   # level 0.18: values at trial 100, raw at 1500
    assert (r["trials_values"], r["trials_raw"], r["ratio"], r["bound"]) == (100, 1500, 15.0, None)
    r = ratio({"values": values, "raw": {**raw, "curve_mean": [0.1] * 2000}}, window=50)
    assert r["trials_raw"] is None and (r["ratio"], r["bound"]) == (20.0, "lower")


def test_neural_tiny(tmp_path):
    pytest.importorskip("torchrl")
    sets = ["trials=4", "algo.pretrain.trials=40", f"algo.pretrain.cache={tmp_path / 'cache'}", "algo.image_every=0"]
    main(["reproduce", "neural", "--out", str(tmp_path / "out"), "--seeds", "1", "--raw-factor", "2",
          "--eval-trials", "2", *QUICK, *sum((["--set", s] for s in sets), [])])
    summary = json.loads((tmp_path / "out" / "neural.json").read_text())
    assert summary["budget"] == 4 and set(summary["greedy"]) == {"tabular", "values", "raw"}
    assert set(summary["baselines"]) == {"always dribble-shoot", "random"}
    runs = {p.name: len((p / "metrics.jsonl").read_text().splitlines()) for p in (tmp_path / "out" / "runs").iterdir()}
    assert runs == {"raw__offense5on4_v1__seed0": 8, "values__offense5on4_v1__seed0": 4, "tabular__offense5on4_v1__seed0": 4}
    for name in ("compare.png", "compare.md", "compare.json", "neural.md"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    md = (tmp_path / "out" / "neural.md").read_text()
    assert "| always dribble-shoot |" in md and ("x (the paper: ~33x" in md or "no ratio" in md)
