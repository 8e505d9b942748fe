"""``mas calibrate``: the protocol's grids, the distance and the choice, and a tiny grid end to end on Ray Tune."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from trainers.calibrate import fit, heldout
from trainers.calibrate.protocol import OFFENSE, PASSING, PROTOCOLS, coarse_points, fine_points

ROOT = Path(__file__).resolve().parents[1]


def test_the_coarse_grids_are_the_declared_ones_with_v0s_values_first():
    assert len(OFFENSE.coarse) == 24 and len(PASSING.coarse) == 12
    assert OFFENSE.coarse[0] == {"defense_speed": 1.5, "shot_rule": "range", "shot_range": 10.0, "mark_gap": 0.8}
    assert PASSING.coarse[0] == {"block_fraction": 0.35, "interceptor_speed": 1.5}
    assert coarse_points(PASSING, "tiny") == list(PASSING.coarse[:2])


@pytest.mark.parametrize("game", sorted(PROTOCOLS))
def test_every_grid_point_is_a_valid_v1_game(game):
    import importlib

    import envs

    protocol = PROTOCOLS[game]
    module = importlib.import_module(envs.GAMES[protocol.name])
    points = [*protocol.coarse, *fine_points(protocol, protocol.coarse[-1], "default")]
    for point in points:
        module.parallel_env(**point).close()   # raises ValueError on an option out of range or inapplicable


def test_the_fine_star_moves_one_parameter_at_a_time_and_stays_in_range():
    star = fine_points(PASSING, {"block_fraction": 0.9, "interceptor_speed": 2.0}, "default")
    assert {"block_fraction": 0.875, "interceptor_speed": 2.0} in star
    assert all(p["block_fraction"] <= 0.9 for p in star)            # 0.925 is outside [0.1, 0.9]: dropped
    assert {"block_fraction": 0.9, "interceptor_speed": 2.125} in star
    assert len(star) == 3
    assert fine_points(PASSING, PASSING.coarse[0], "tiny") == []


def test_the_distance_is_the_rms_in_percentage_points():
    target = {"success": 0.5, "failure": 0.5}
    assert fit.distance({"success": 0.5, "failure": 0.5}, target) == 0
    assert fit.distance({"success": 0.6, "failure": 0.3}, target) == pytest.approx(100 * (0.025 ** 0.5))


def test_the_choice_is_the_nearest_mean_and_the_first_on_a_tie():
    target = PASSING.target
    near = fit.aggregate({"a": 1}, [dict(target), {"success": 0.3, "failure": 0.4, "draw": 0.3}], target)
    far = fit.aggregate({"a": 2}, [{"success": 0.9, "failure": 0.05, "draw": 0.05}] * 2, target)
    twin = fit.aggregate({"a": 3}, near["per_seed"], target)
    assert fit.choose([far, near, twin], target)["point"] == {"a": 1}
    assert near["distance_se"] is not None and len(near["distances"]) == 2


@pytest.mark.parametrize("game", sorted(PROTOCOLS))
def test_a_rerun_plays_v0s_values_where_its_points_are_silent_and_gives_the_committed_stars(game):
    """Everything not fitted stays at v0's value (docs/calibration.md), not at v1's defaults, which are the
    calibration's last choice: so a rerun of the protocol measures the very points it measured then."""
    protocol = PROTOCOLS[game]
    committed = json.loads((ROOT / "docs" / "calibration" / protocol.name / "calibration.json").read_text())
    coarse = committed["rows"][:len(protocol.coarse)]
    assert [r["point"] for r in coarse] == list(protocol.coarse)
    star = fine_points(protocol, fit.choose(coarse, protocol.target)["point"], "default")
    assert star == [r["point"] for r in committed["rows"][len(protocol.coarse):]]
    if game == "offense5on4":       # the one option v1's defaults moved that the coarse points leave out
        assert "game.options.kick_speed=5.0" in fit.overrides(protocol, protocol.coarse[1])
        budget = protocol.budgets["default"]
        assert "kick_speed=5.0" in heldout.command(protocol, "fig15", budget, 1, protocol.coarse[1])
        assert "kick_speed" not in heldout.command(protocol, "fig15", budget, 0, None)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("calibrate") / "pass3on1"
    proc = subprocess.run([sys.executable, "-m", "trainers.cli", "calibrate", "pass3on1", "--out", str(out),
                           "--grid", "tiny", "--workers", "2"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_a_tiny_grid_on_ray_tune_writes_every_points_distance_the_choice_and_the_heldout_checks(tiny):
    result = json.loads((tiny / "calibration.json").read_text())
    assert [r["point"] for r in result["rows"]] == list(PASSING.coarse[:2])
    for row in result["rows"]:
        assert len(row["per_seed"]) == 2 and row["distance_se"] is not None
        assert row["distance"] == pytest.approx(sum(row["distances"]) / 2)
    assert result["chosen"] == min(result["rows"], key=lambda r: r["distance"])["point"]
    assert set(result["heldout"]) == {"v0", "v1"}
    ids = [c["id"] for c in result["heldout"]["v1"]["claims"]]
    assert ids == list(PASSING.heldout_claims)
    assert all(c["held"].startswith(("held", "did not hold")) for c in result["heldout"]["v0"]["claims"])
    assert any((tiny / "tune").iterdir())                                   # the Tune experiment, restorable
    md = (tiny / "calibration.md").read_text()
    for row in result["rows"]:
        assert fit.label(row["point"]) in md
    assert "Held-out checks" in md and "mas reproduce table1" in md


def test_the_choice_does_not_move_when_the_heldout_checks_change(tiny, monkeypatch):
    """The same folder again (Tune restores, measurements reused), with the held-out checks replaced by
    opposite verdicts: the chosen point and every fit row stay as they were."""
    from trainers.calibrate import calibrate

    first = json.loads((tiny / "calibration.json").read_text())
    seen = []
    for held in ("held on all 5 seeds", "did not hold (0 of 5 seeds)"):
        fake = {v: {"claims": [{"id": i, "text": i, "paper": "", "ours": "x", "held": held, "heldout": True}
                               for i in PASSING.heldout_claims], "commands": {}} for v in ("v0", "v1")}
        monkeypatch.setattr(heldout, "run", lambda *a, fake=fake: fake)
        seen.append(calibrate("pass3on1", tiny, grid="tiny", workers=1))
    for result in seen:
        assert result["chosen"] == first["chosen"]
        assert [r["per_seed"] for r in result["rows"]] == [r["per_seed"] for r in first["rows"]]


def test_an_unknown_game_exits_2_with_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "trainers.cli", "calibrate", "chess", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "chess" in proc.stderr.strip().splitlines()[-1]
