"""Env speed: frames/s, decisions/s, simulated s per wall s, and full frame vs bare `space.step`.

Runs every registered game with uniformly random actions for the deciding agents and every scripted
player running, single process. The bare-step baseline is timed in the same run on the same scenes:

- *in play* (the target's baseline): the run is repeated exactly (same seeds, same actions) with a
  timer around each of the env's own `cpSpaceStep` calls, so the baseline is the mean bare physics
  step of the very scenes the frames simulated (contacts, ball at a robot, ...); the first step of
  an episode, which goes through pymunk's validating `Space.step`, is not timed;
- *after the run*: the env's space as the last episode left it, stepped 20 000 times in a row with
  the bodies coasting: one scene's cost, which depends on where the episode ended; printed for
  reference.

The in-play figure is the scenes' cost, not a cold cache's (docs/benchmarks.md has the check).

Frame times come from the untimed pass. Target for 5-on-4: >= 1000 simulated s per wall s and a full
frame <= 20x the bare step (in play).

Versions side by side: for every game family run in more than one version (by default all of them:
v0 and v1, v1 at its defaults, which are v0's values), the last lines give each later version's
frames/s over v0's. With `--repeats K` each game runs K times, interleaved, and its fastest run counts
(the others' noise on a shared machine is one-sided).

    python benchmarks/env_speed.py [--decisions 3000] [--games pass3on1_v0 pass3on1_v1 ...] [--repeats 3]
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
import envs.world as world_module  # noqa: E402

_cp_space_step = world_module._cp_space_step


def bare_step_seconds(world, dt: float, repeats: int = 20000) -> float:
    """One `cpSpaceStep` of the scene, called the way `World.step` calls it (no pymunk wrapper)."""
    step, space = _cp_space_step, world._cp_space
    t = time.perf_counter()
    for _ in range(repeats):
        step(space, dt)
    return (time.perf_counter() - t) / repeats


def play(name: str, decisions: int, seed: int = 0):
    """The random-play run: (env, frames, decisions, episodes, wall seconds)."""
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
    return env, frames, done_decisions, episode, time.perf_counter() - t


def timer_overhead_seconds(n: int = 100_000) -> float:
    """What the timer adds to one timed call: a timed no-op C call minus an untimed one."""
    clock, noop, space = time.perf_counter, world_module._lib.cpSpaceSetIterations, world_module._lib.cpSpaceNew()
    acc = [0.0, 0]
    t = clock()
    for _ in range(n):
        noop(space, 10)
    plain = (clock() - t) / n
    for _ in range(n):
        t = clock()
        noop(space, 10)
        acc[0] += clock() - t
        acc[1] += 1
    world_module._lib.cpSpaceFree(space)
    return max(acc[0] / n - plain, 0.0)


def in_play_step_seconds(name: str, decisions: int, seed: int = 0) -> tuple[float, int]:
    """Mean duration of the env's own `cpSpaceStep` calls over a repeat of the run (and their count),
    less the timer's own cost."""
    clock = time.perf_counter
    acc = [0.0, 0]

    def timed_step(space, dt):
        t = clock()
        _cp_space_step(space, dt)
        acc[0] += clock() - t
        acc[1] += 1

    world_module._cp_space_step = timed_step
    try:
        play(name, decisions, seed)
    finally:
        world_module._cp_space_step = _cp_space_step
    return acc[0] / max(acc[1], 1) - timer_overhead_seconds(), acc[1]


def measure(name: str, decisions: int, seed: int = 0) -> dict:
    env, frames, done_decisions, episode, wall = play(name, decisions, seed)
    p = env.world.params
    # The scene the last episode left (reset first if it ended), coasting.
    if not env.agents:
        env.reset(seed=seed + episode + 1)
        env.step({a: 0 for a in env.agents})
    after = bare_step_seconds(env.world, p.frame_dt / p.substeps)
    bare, n_steps = in_play_step_seconds(name, decisions, seed)
    frame_s = wall / frames
    return {
        "game": name,
        "frames_per_s": frames / wall,
        "decisions_per_s": done_decisions / wall,
        "sim_s_per_wall_s": frames * p.frame_dt / wall,
        "episodes": episode + 1,
        "frame_us": frame_s * 1e6,
        "bare_step_us": bare * 1e6,
        "bare_steps_timed": n_steps,
        "bare_step_after_run_us": after * 1e6,
        "frame_over_bare_step": frame_s / bare,
        "frame_over_frame_physics": frame_s / (bare * p.substeps),
    }


def version_ratios(results: dict[str, dict]) -> list[tuple[str, str, float]]:
    """(a later version, v0, its frames/s over v0's) for every family measured in v0 and a later version."""
    out = []
    for name, r in results.items():
        v0 = envs.GAMES[f"{envs.family(name)}_v0"]
        base = next((n for n in results if envs.GAMES[n] == v0), None)
        if base is not None and envs.GAMES[name] != v0:
            out.append((name, base, r["frames_per_s"] / results[base]["frames_per_s"]))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=3000)
    ap.add_argument("--games", nargs="*", default=list(envs.VERSIONED), choices=sorted(envs.GAMES),
                    metavar="GAME", help=f"registered game names ({', '.join(sorted(envs.GAMES))})")
    ap.add_argument("--repeats", type=int, default=1, help="runs per game, interleaved; the fastest counts")
    args = ap.parse_args(argv)
    print(f"{'game':<15} {'frames/s':>9} {'decisions/s':>11} {'sim s/wall s':>12} {'frame us':>9} "
          f"{'bare step us':>12} {'frame/step':>10} {'frame/physics':>13} {'step after run us':>17}")
    results: dict[str, dict] = {}
    for _ in range(max(1, args.repeats)):
        for name in args.games:
            try:
                importlib.import_module(envs.GAMES[name])
            except ImportError as e:
                print(f"{name:<15} not available: {e}")
                continue
            r = measure(name, args.decisions)
            if name not in results or r["frames_per_s"] > results[name]["frames_per_s"]:
                results[name] = r
    for r in results.values():
        print(f"{r['game']:<15} {r['frames_per_s']:9.0f} {r['decisions_per_s']:11.0f} {r['sim_s_per_wall_s']:12.0f} "
              f"{r['frame_us']:9.1f} {r['bare_step_us']:12.2f} {r['frame_over_bare_step']:10.1f} "
              f"{r['frame_over_frame_physics']:13.1f} {r['bare_step_after_run_us']:17.2f}")
    print("bare step: the env's own physics steps timed in a repeat of the run (same scenes); "
          "frame/physics: a frame over its substeps' bare steps")
    for later, v0, ratio in version_ratios(results):
        print(f"{later} / {v0} frames/s: {ratio:.3f}")


if __name__ == "__main__":
    main()
