"""v0 stays bit for bit: its games replay the golden trajectories of `tests/golden/` exactly."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("golden_record", Path(__file__).parent / "golden" / "record.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)
RECORDED = json.loads(golden.GOLDEN.read_text())
CASES = {name: (family, options, seeds, steps) for name, family, options, seeds, steps in golden.CASES}


def assert_replays(name: str, make) -> None:
    family, options, seeds, steps = CASES[name]
    recorded = RECORDED[name]["trajectories"]
    assert [t["seed"] for t in recorded] == list(seeds)
    for want in recorded:
        got = golden.trajectory(make, options, want["seed"], steps)
        if got["sha256"] != want["sha256"]:
            pairs = zip(got["step_digests"].split(), want["step_digests"].split())
            first = next((k for k, (a, b) in enumerate(pairs) if a != b), None)
            pytest.fail(f"{name}, seed {want['seed']}: drifted from the golden trajectory at record {first} "
                        f"(record 0 is the first reset); outcomes {got['outcomes'][:8]} vs {want['outcomes'][:8]}")
        assert got == want


def test_the_golden_file_holds_every_case():
    assert set(RECORDED) == set(CASES)
    for name, (family, options, seeds, steps) in CASES.items():
        assert RECORDED[name]["game"] == family and len(RECORDED[name]["trajectories"]) == len(seeds)


@pytest.mark.parametrize("name", sorted(CASES))
def test_v0_replays_its_golden_trajectories_bit_for_bit(name):
    assert_replays(name, golden.v0_maker(CASES[name][0]))
