"""v0 stays bit for bit: its games replay the golden trajectories of `tests/golden/` exactly."""

from __future__ import annotations

import importlib.util
import json
import dataclasses
import math
from pathlib import Path

import pytest

import envs
from envs.options import free_options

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


# Golden cases v1 cannot play: options outside v1's physical ranges.
NOT_V1 = {"offense5on4_replan_every_frame": "shot_noise"}  # v1 has no noiseless shots


def v1_maker(family: str):
    """v1 with each calibratable option (and the shot rule) at v0's value: v1's own defaults are the
    calibrated ones. v0's `shot_range=inf` is v1's `shot_range=None`."""
    v1 = envs.make(f"{family}_v1").Options
    v0 = envs.make(f"{family}_v0").Options
    names = set(free_options(v1)) | ({"shot_rule"} & {f.name for f in dataclasses.fields(v1)})
    v0_values = {name: getattr(v0, name) for name in names if hasattr(v0, name)}

    def make(**options):
        given = {**v0_values, **options}
        if given.get("shot_range") == math.inf:
            given["shot_range"] = None
        if "shot_rule" in given:   # v0's values of the other rule's options are not v1 options there
            for name in set(v1(shot_rule=given["shot_rule"]).inapplicable()) - set(options):
                given.pop(name, None)
        return envs.make(f"{family}_v1", **given)
    return make


@pytest.mark.parametrize("name", sorted(set(CASES) - set(NOT_V1)))
def test_v1_at_v0s_values_replays_v0s_golden_trajectories(name):
    assert_replays(name, v1_maker(CASES[name][0]))


@pytest.mark.parametrize("name", sorted(NOT_V1))
def test_v1_rejects_the_golden_cases_it_cannot_play(name):
    family, options, _, _ = CASES[name]
    with pytest.raises(ValueError, match=NOT_V1[name]):
        v1_maker(family)(**options)
