"""``mas reproduce all``: one report of every experiment, its results.json schema, its claim lines, and the
README's results section rendered from the committed results.json."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from trainers.cli import main
from trainers.reproduce.claims import CLAIMS, judge, verdict
from trainers.reproduce.report import BEGIN, END, readme_section, readme_with
from trainers.reproduce.schema import Results

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--seeds", "2", "--set", "trials=30", "--set", "offense5on4:algo.pretrain.trials=40", "--eval-trials", "4",
        "--raw-factor", "2"]


@pytest.fixture(scope="module")
def tiny_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("all") / "report"
    main(["reproduce", "all", "--out", str(out), "--game-version", "1", *TINY])
    return out


def test_the_report_of_a_tiny_run_has_every_section_and_a_valid_results_json(tiny_report):
    results = json.loads((tiny_report / "results.json").read_text())
    Results.model_validate(results)
    section = results["versions"]["v1"]
    assert set(section["experiments"]) == {"fig7", "table1", "fig13", "fig15", "neural"}
    assert {c["experiment"] for c in section["claims"]} == {"fig7", "table1", "fig13", "fig15", "neural"}
    assert all(len(c["per_seed"]) == (1 if c["id"] == "neural_ratio" else 2) for c in section["claims"])
    report = (tiny_report / "report.md").read_text()
    for heading in ("## Claims", "## Fig. 7", "## Table 1", "## Fig. 13", "## Fig. 15", "## The neural gate",
                    "## Figures"):
        assert heading in report, heading
    assert "nan" not in report.lower()
    for pngs in section["pngs"].values():
        for png in pngs:
            assert (tiny_report / png).is_file(), png
    assert results["machine"]["cpus"] and results["packages"]["numpy"]


def test_a_second_game_version_goes_beside_the_first_and_finished_runs_are_reused(tiny_report, capsys):
    stamp = {p: p.stat().st_mtime_ns for p in tiny_report.glob("v1/*/runs/*/metrics.jsonl")}
    main(["reproduce", "all", "--out", str(tiny_report), "--game-version", "0", *TINY])
    results = json.loads((tiny_report / "results.json").read_text())
    assert set(results["versions"]) == {"v0", "v1"}
    assert {p: p.stat().st_mtime_ns for p in tiny_report.glob("v1/*/runs/*/metrics.jsonl")} == stamp
    header = next(line for line in (tiny_report / "report.md").read_text().splitlines() if line.startswith("| claim"))
    assert header == "| claim | paper | v0 | v1 |"


def _fig7(stage3: list[tuple[float, float]]) -> dict:
    """Fig. 7 data whose seeds have (multi, mono) stage-3 means as given; the rest harmless."""
    def stats(s3):
        return {"stage1_end": 0.7, "stage2_mean": 0.5, "stage2_end": 0.6, "stage3_mean": s3}
    configs = {"multi_schedule": [stats(a) for a, _ in stage3], "mono_schedule": [stats(b) for _, b in stage3],
               "multi_noschedule": [stats(0.1)] * len(stage3), "mono_noschedule": [stats(0.3)] * len(stage3)}
    return {"results": {"configs": {n: {"stages_per_seed": v} for n, v in configs.items()}}, "details": None}


def test_a_claim_line_reads_did_not_hold_when_the_data_breaks_it():
    gap = next(c for c in CLAIMS if c.id == "fig7_gap")
    held = judge(gap, _fig7([(0.8, 0.5), (0.75, 0.55), (0.9, 0.5)]))
    assert held["per_seed"] == [True, True, True] and held["held"] == "held on all 3 seeds"
    some = judge(gap, _fig7([(0.8, 0.5), (0.6, 0.55), (0.5, 0.5)]))
    assert some["held"] == "held on 1 of 3 seeds"
    broken = judge(gap, _fig7([(0.5, 0.5), (0.55, 0.6), (0.4, 0.5)]))
    assert broken["held"] == "did not hold (0 of 3 seeds)" and broken["ours"] == "-5.0 points"
    assert verdict([]) == "did not hold (0 of 0 seeds)"


def test_readme_with_refuses_a_readme_without_markers():
    with pytest.raises(ValueError, match="markers"):
        readme_with("# no markers here\n", "x")
    section = readme_section({"versions": {}, "seeds": 1, "command": "c"})
    assert section.startswith(BEGIN) and section.endswith(END)
    results = copy.deepcopy({"versions": {"v1": {"claims": []}}, "seeds": 1, "command": "c"})
    assert "| the paper's claim | held on, v1 |" in readme_section(results)


def test_the_readmes_results_section_is_what_the_committed_results_json_renders():
    from trainers.reproduce.report import readme_difference

    results = json.loads((ROOT / "docs" / "results" / "results.json").read_text(encoding="utf-8"))
    Results.model_validate(results)
    assert readme_difference((ROOT / "README.md").read_text(encoding="utf-8"), results) is None


def test_an_edited_readme_results_table_fails_the_check():
    from trainers.reproduce.report import readme_difference

    results = json.loads((ROOT / "docs" / "results" / "results.json").read_text(encoding="utf-8"))
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index(BEGIN)
    row = text.index("\n| ", text.index("|---", start)) + 1          # the first claim row
    cell = text.index(" | ", row) + 3                                  # its first count
    edited = text[:cell] + "99 % " + text[cell:]
    difference = readme_difference(edited, results)
    assert difference is not None and "99 %" in difference
    assert readme_difference(text.replace(END, ""), results) == "README.md has no results markers"
