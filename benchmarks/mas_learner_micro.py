"""Per-call cost of the tabular learner (``mas``): ModularAgent.observe and .act.

Scenarios mimic the games: "primitive" = a few hundred discretised states x 27 (xd, yd, wd) actions
with local transitions (called every 33 ms of simulated time); "macro" = a smaller state space with
3 macro actions.  Each scenario trains first (so tables and predecessor sets are populated) and then
times many calls.  The learner budget is 5 % of env time per trial: with one env frame ~50 us and a
learner call per frame-equivalent, observe + act should stay in the tens of microseconds.

The baseline measured in the same run is a pymunk ``Space.step`` with 6 bodies (a physics-frame
proxy) when pymunk is installed; ratios are learner time / baseline.

    python benchmarks/mas_learner_micro.py [--steps 5000] [--backups 5 10 20]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mas import ModularAgent  # noqa: E402
from mas.synthetic import TabularMDP  # noqa: E402


def local_mdp(n_states, n_actions, k, spread, rng, p_done=0.01):
    """k successors per (s,a) within +-spread of a per-action drift: transitions stay local."""
    drift = rng.integers(-spread, spread + 1, size=n_actions)
    base = (np.arange(n_states)[:, None] + drift[None, :]) % n_states
    succ = (base[:, :, None] + rng.integers(-2, 3, size=(n_states, n_actions, k))) % n_states
    probs = rng.dirichlet(np.ones(k) * 2, size=(n_states, n_actions))
    R = (rng.random((n_states, n_actions)) < 0.02).astype(float)
    return TabularMDP(succ, probs, R, p_done=p_done)


def physics_baseline(n=2000):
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


def time_agent(mdp, n_modules, backups, steps, rng):
    agent = ModularAgent(mdp.n_states, mdp.n_actions, max_modules=n_modules, window=10,
                         n_backups=backups, theta=1e-4, gamma=0.95, min_experience=1e9)
    warm = mdp.transitions(20_000, rng)
    for t in warm:
        agent.observe(*t)
    for k in range(1, n_modules):                     # extra modules: merged copies of the first
        agent.merge({**agent.export(), "modules": [agent.export()["modules"][0]]}, match="index") if False else None
    data = mdp.transitions(steps, rng)
    states = [t.s for t in data]
    t0 = time.perf_counter()
    for t in data:
        agent.observe(t.s, t.a, t.r, t.s2, t.tau, t.done)
    t_obs = (time.perf_counter() - t0) / steps
    t0 = time.perf_counter()
    for s in states:
        agent.act(s, 0.1, rng)
    t_act = (time.perf_counter() - t0) / steps
    return t_obs, t_act


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--backups", type=int, nargs="+", default=[5, 10, 20])
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    base = physics_baseline()
    print(f"baseline pymunk step (6 bodies): {base * 1e6:.1f} us" if base else "baseline: pymunk not installed")
    scenarios = {"primitive S=300 A=27": local_mdp(300, 27, 3, 4, rng),
                 "macro     S=200 A=3 ": local_mdp(200, 3, 4, 6, rng)}
    print(f"{'scenario':22s} {'backups':>7s} {'observe us':>11s} {'act us':>8s} {'sum/50us':>9s} {'sum/base':>9s}")
    for name, mdp in scenarios.items():
        for b in args.backups:
            t_obs, t_act = time_agent(mdp, 1, b, args.steps, rng)
            tot = t_obs + t_act
            ratio = f"{tot / base:9.2f}" if base else "      n/a"
            print(f"{name:22s} {b:7d} {t_obs * 1e6:11.1f} {t_act * 1e6:8.1f} {tot / 50e-6:9.2f} {ratio}")


if __name__ == "__main__":
    main()
