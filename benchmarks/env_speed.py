"""Env speed: frames/s, decisions/s, simulated s per wall s, and full frame vs bare `space.step`.

Runs every registered game with uniformly random actions for the deciding agents and every scripted
player running, single process. The bare-step baseline is timed in the same run on the same scene
(the env's own pymunk Space right after the measured episodes), so machine noise cancels in the ratio.

    python benchmarks/env_speed.py [--decisions 3000] [--games pass3on1 offense5on4]
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import envs  # noqa: E402
from envs.world import _cp_space_step  # noqa: E402


def bare_step_seconds(world, dt: float, repeats: int = 20000) -> float:
    """One `cpSpaceStep` of the scene, called the way `World.step` calls it (no pymunk wrapper)."""
    step, space = _cp_space_step, world._cp_space
    t = time.perf_counter()
    for _ in range(repeats):
        step(space, dt)
    return (time.perf_counter() - t) / repeats


def measure(name: str, decisions: int, seed: int = 0) -> dict:
    env = envs.make(name)
    rng = np.random.default_rng(seed)
    episode = 0
    env.reset(seed=seed)
    frames = done_decisions = 0
    t = time.perf_counter()
    while done_decisions < decisions:
        if not env.agents:
            episode += 1
            env.reset(seed=seed + episode)
        actions = {a: int(rng.integers(env.action_space(a).n)) for a in env.agents}
        _, _, _, _, info = env.step(actions)
        frames += info[env.possible_agents[0]]["frames"]
        done_decisions += 1
    wall = time.perf_counter() - t
    p = env.world.params
    # Same scene: the env's space as the last episode left it (reset first if it ended).
    if not env.agents:
        env.reset(seed=seed + episode + 1)
        env.step({a: 0 for a in env.agents})
    bare = bare_step_seconds(env.world, p.frame_dt / p.substeps)
    frame_s = wall / frames
    return {
        "game": name,
        "frames_per_s": frames / wall,
        "decisions_per_s": done_decisions / wall,
        "sim_s_per_wall_s": frames * p.frame_dt / wall,
        "episodes": episode + 1,
        "frame_us": frame_s * 1e6,
        "bare_step_us": bare * 1e6,
        "frame_over_bare_step": frame_s / bare,
        "frame_over_frame_physics": frame_s / (bare * p.substeps),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=3000)
    ap.add_argument("--games", nargs="*", default=sorted(envs.GAMES))
    args = ap.parse_args(argv)
    print(f"{'game':<12} {'frames/s':>9} {'decisions/s':>11} {'sim s/wall s':>12} {'frame us':>9} "
          f"{'bare step us':>12} {'frame/step':>10} {'frame/physics':>13}")
    for name in args.games:
        try:
            importlib.import_module(envs.GAMES[name])
        except ImportError as e:
            print(f"{name:<12} not available: {e}")
            continue
        r = measure(name, args.decisions)
        print(f"{r['game']:<12} {r['frames_per_s']:9.0f} {r['decisions_per_s']:11.0f} {r['sim_s_per_wall_s']:12.0f} "
              f"{r['frame_us']:9.1f} {r['bare_step_us']:12.2f} {r['frame_over_bare_step']:10.1f} "
              f"{r['frame_over_frame_physics']:13.1f}")


if __name__ == "__main__":
    main()
