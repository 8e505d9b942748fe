"""Per-call cost of the tabular learner (``mas``): ModularAgent.observe and .act.

Scenarios mimic the games: "primitive" = 300 discretised states x 27 (xd, yd, wd) actions with local
transitions (a learner call every 33 ms of simulated time); "macro" = 200 states x 3 macro actions.
Each agent first learns 20 000 transitions (tables and predecessor sets populated), then observe and
act are timed over ``--steps`` calls (median of 5 blocks).  "2 modules" agents were trained on two
dynamics and assigned a module to each, so observe scores two models.

Target: learner time <= 5 % of env time per trial.  Ratios are printed against (a) the stated
~50 us cost of one env frame and (b) a baseline measured in this run on this machine: a pymunk
``Space.step`` with 6 bodies when pymunk is installed (a physics-only lower bound of a frame).

    python benchmarks/mas_learner_micro.py [--steps 4000] [--backups 10 30 100]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mas import ModularAgent  # noqa: E402
from mas.synthetic import TabularMDP  # noqa: E402


def local_mdp(n_states, n_actions, k, spread, seed, p_done=0.01):
    """k successors per (s,a) near a per-action drift of the state index: transitions stay local."""
    rng = np.random.default_rng(seed)
    drift = rng.integers(-spread, spread + 1, size=n_actions)
    base = (np.arange(n_states)[:, None] + drift[None, :]) % n_states
    succ = (base[:, :, None] + rng.integers(-2, 3, size=(n_states, n_actions, k))) % n_states
    probs = rng.dirichlet(np.ones(k) * 2, size=(n_states, n_actions))
    R = (rng.random((n_states, n_actions)) < 0.02).astype(float)
    return TabularMDP(succ, probs, R, p_done=p_done)


def physics_baseline(n=5000):
    try:
        import pymunk
    except ImportError:
        return None
    space = pymunk.Space()
    for i in range(6):
        body = pymunk.Body(1.0, pymunk.moment_for_circle(1.0, 0, 0.25))
        body.position = (i * 0.7, (i % 2) * 0.5)
        body.velocity = (1.0, -0.5 * i)
        space.add(body, pymunk.Circle(body, 0.25))
    t0 = time.perf_counter()
    for _ in range(n):
        space.step(1 / 300)
    return (time.perf_counter() - t0) / n


def trained_agent(mdps, backups, seed):
    rng = np.random.default_rng(seed)
    first = mdps[0]
    agent = ModularAgent(first.n_states, first.n_actions, max_modules=len(mdps), window=10,
                         n_backups=backups, theta=1e-4, gamma=0.95, min_experience=2000)
    for mdp in mdps:
        for t in mdp.transitions(20_000, rng):
            agent.observe(*t)
    assert agent.n_modules == len(mdps), agent.n_modules
    return agent


def time_calls(agent, mdp, steps, seed, blocks=5):
    rng = np.random.default_rng(seed)
    obs, act = [], []
    for _ in range(blocks):
        data = mdp.transitions(steps, rng)
        t0 = time.perf_counter()
        for t in data:
            agent.observe(t.s, t.a, t.r, t.s2, t.tau, t.done)
        obs.append((time.perf_counter() - t0) / steps)
        t0 = time.perf_counter()
        for t in data:
            agent.act(t.s, 0.1, rng)
        act.append((time.perf_counter() - t0) / steps)
    return statistics.median(obs), statistics.median(act)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--backups", type=int, nargs="+", default=[10, 30, 100])
    args = ap.parse_args(argv)
    base = physics_baseline()
    print(f"baseline pymunk step (6 bodies): {base * 1e6:.1f} us" if base else "baseline: pymunk not installed")
    scenarios = {
        "primitive S=300 A=27": [local_mdp(300, 27, 3, 4, seed=1)],
        "macro     S=200 A=3 ": [local_mdp(200, 3, 4, 6, seed=2)],
        "macro 2 modules     ": [local_mdp(200, 3, 4, 6, seed=2), local_mdp(200, 3, 4, 6, seed=3)],
    }
    print(f"{'scenario':21s} {'budget':>6s} {'observe us':>10s} {'act us':>7s} "
          f"{'total/50us':>10s} {'total/base':>10s}")
    for name, mdps in scenarios.items():
        for b in args.backups:
            agent = trained_agent(mdps, b, seed=10)
            t_obs, t_act = time_calls(agent, mdps[-1], args.steps, seed=20)
            tot = t_obs + t_act
            ratio = f"{tot / base:10.1f}" if base else "       n/a"
            print(f"{name:21s} {b:6d} {t_obs * 1e6:10.1f} {t_act * 1e6:7.1f} {tot / 50e-6:10.2f} {ratio}")


if __name__ == "__main__":
    main()
