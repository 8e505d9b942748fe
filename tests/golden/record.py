"""Golden trajectories of the v0 games: what `tests/test_golden.py` holds v0 (and v1 at v0's values) to.

Each case plays a game with a fixed option set from a few seeds: a sequence of seeded random actions
over as many episodes as the steps need (episode k reset with seed `seed + 1000 * k`). Every reset and
step is reduced to a sha256 digest of what it returned and of the world after it: each agent's
observation bytes, rewards, terminations, truncations, infos, the bodies' float64 state rows, the
kickers' cooldowns, the frame counter and `state()`. The file keeps a 16-hex prefix per step (to name
the first step that drifted), a full digest per trajectory, and a few raw values (outcomes, the last
global state) to read a drift by.

Regenerate (only when v0 is meant to change, which it is not):

    .venv/bin/python tests/golden/record.py            # writes tests/golden/v0_trajectories.json
"""

from __future__ import annotations

import hashlib
import json
import math
import struct
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import envs  # noqa: E402

GOLDEN = Path(__file__).with_name("v0_trajectories.json")

# (case name, game family, construction options, seeds, steps per seed)
CASES = [
    ("pass3on1_primitive", "pass3on1", {}, (0, 1, 2, 3), 300),
    ("pass3on1_macro_schedule", "pass3on1",
     {"passer_actions": "macro", "interceptor": "schedule", "schedule_stage": 2}, (0, 1), 200),
    ("pass3on1_macro_learning", "pass3on1", {"passer_actions": "macro", "interceptor": "learning"}, (0, 1), 200),
    ("pass3on1_noisy_left", "pass3on1",
     {"interceptor": "left", "noise_image": 0.05, "noise_bearing": 0.02, "noise_distance": 0.03}, (3,), 300),
    ("offense5on4_default", "offense5on4", {}, (0, 1, 2), 200),
    ("offense5on4_distance_order", "offense5on4",
     {"receiver_order": "distance", "shot_range": math.inf, "penalty_ban_time": 0.0}, (4,), 150),
    ("offense5on4_noisy", "offense5on4",
     {"noise_image": 0.05, "noise_bearing": 0.02, "noise_distance": 0.03}, (5,), 150),
    ("offense5on4_replan_every_frame", "offense5on4",
     {"defense_reward": "zero", "script_period": 1, "shot_noise": 0.0, "mark_gap": 1.2}, (6,), 100),
]


def _info_text(infos: dict) -> str:
    return repr([(a, sorted(infos[a].items())) for a in sorted(infos)])


def _world_bytes(env) -> bytes:
    w = env.world
    return (np.asarray(w.s, dtype=np.float64).tobytes() + w.cooldown.tobytes()
            + struct.pack("<q", w.frame) + env.state().tobytes())


def trajectory(make, options: dict, seed: int, steps: int) -> dict:
    """Digests of one case's trajectory from `seed`; `make(**options)` builds the game."""
    env = make(**options)
    rng = np.random.default_rng(seed)
    digests, outcomes = [], []
    whole = hashlib.sha256()

    def record(*parts: bytes) -> None:
        h = hashlib.sha256(b"".join(parts))
        digests.append(h.hexdigest()[:16])
        whole.update(h.digest())

    episode = 0
    obs, infos = env.reset(seed=seed)
    record(b"reset", *(obs[a].tobytes() for a in sorted(obs)), _info_text(infos).encode(), _world_bytes(env))
    for _ in range(steps):
        if not env.agents:
            episode += 1
            obs, infos = env.reset(seed=seed + 1000 * episode)
            record(b"reset", *(obs[a].tobytes() for a in sorted(obs)), _info_text(infos).encode(), _world_bytes(env))
        actions = {a: int(rng.integers(env.action_space(a).n)) for a in env.agents}
        obs, rew, term, trunc, infos = env.step(actions)
        record(repr(sorted(actions.items())).encode(), *(obs[a].tobytes() for a in sorted(obs)),
               repr([(a, rew[a], term[a], trunc[a]) for a in sorted(rew)]).encode(), _info_text(infos).encode(),
               _world_bytes(env))
        if not env.agents:
            outcomes.append(infos[env.possible_agents[0]].get("outcome"))
    return {"seed": seed, "steps": steps, "sha256": whole.hexdigest(), "step_digests": " ".join(digests),
            "outcomes": outcomes, "last_state": [float(v) for v in env.state()]}


def v0_maker(family: str):
    return lambda **options: envs.make(f"{family}_v0", **options)


def record_all(maker=v0_maker) -> dict:
    """Every case's trajectories, as the golden file holds them; `maker(family)` gives the constructor."""
    out = {}
    for name, family, options, seeds, steps in CASES:
        make = maker(family)
        out[name] = {"game": family, "options": {k: (repr(v) if isinstance(v, float) and not math.isfinite(v) else v)
                                                 for k, v in options.items()},
                     "trajectories": [trajectory(make, options, s, steps) for s in seeds]}
    return out


def main() -> None:
    cases = record_all()
    # One line per trajectory: the file stays small and a drift shows as changed lines, case by case.
    text = "{\n" + ",\n".join(
        f'{json.dumps(name)}: {{"game": {json.dumps(case["game"])}, '
        f'"options": {json.dumps(case["options"], sort_keys=True)}, "trajectories": [\n'
        + ",\n".join(json.dumps(t, sort_keys=True) for t in case["trajectories"]) + "]}"
        for name, case in cases.items()) + "\n}\n"
    assert json.loads(text) == cases
    GOLDEN.write_text(text)
    print(f"wrote {GOLDEN.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
