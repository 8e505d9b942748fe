"""Learner speed in the Fig. 7 runs: learner time as a fraction of env time, and the Fig. 7 wall time.

1. One run of ``configs/pass3on1_multi_schedule.yaml`` (or ``--config``, e.g. the Table 1 duel's
   ``configs/duel1v1.yaml``) in this process (``--trials``, default the config's: 750): per trial, the
   time that is not env time (the learner's: discretising, holding, action selection, model update,
   prioritized-sweeping planning, module selection and assignment, the between-episode replan, the
   episode's per-learner record, and the team's per-step loop) and the env time (``env.reset`` and
   ``env.step``: physics, sensors), both measured in the same run.
   A second run with timers around the learner's calls splits that time into the compiled env steps
   that only held the action (discretise, hold: ``mas.holding``) and those that also decided (model
   update, planning, module selection, the next action: ``mas.play``), what Python finishes of them,
   the episode's start and end, its per-learner records, the between-episode replan and the rest: the
   team's per-step loop. The learner time the target counts, model update + planning + selection, is
   the steps that decided, what Python finished of them, the held transitions learned at the
   episode's end (learning by episode) and the replan, against that run's env time (its timers
   included: an upper bound). Target: <= 5 % of env time.
2. Where the rest of the learner time comes from: the env outputs of a third run, recorded (not the
   first: keeping them slows the env), are played back to a fresh team, which makes the same decisions
   (checked: every step is given the recorded actions), so it does the same work, but with nothing
   between its calls its caches stay warm; and again with a sweep over ``--sweep-mb`` of memory
   (default 8) after each env step, standing in for what the env's step evicts; then both replays again
   with the timers of 1., part by part beside the live run.
3. The wall time of the four Fig. 7 runs (one seed each) on ``--workers`` processes (default 2),
   as ``mas reproduce fig7 --seeds 1`` runs them (TensorBoard off). Target: <= 2 minutes on 2 cores.

    python benchmarks/learner_speed.py [--config C] [--trials N] [--sweep-mb 8] [--workers 2] [--skip-fig7]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from trainers.config import load_config  # noqa: E402
from trainers.games import make_env  # noqa: E402
from trainers.algorithms.modular.team import TabularTeam
from trainers.seeding import episode_seed  # noqa: E402
from mas import ModularAgent  # noqa: E402


FIG7_MULTI = ROOT / "configs" / "pass3on1_multi_schedule.yaml"


def _train(n: int, path: Path = FIG7_MULTI, wrap=None) -> tuple[float, float, int, float]:
    """(learner s, env s, env steps, wall s) of the first n trials of the run of config ``path`` (played on
    ``wrap(env)`` if given)."""
    config = load_config(path)
    env = make_env(config.game)
    team = TabularTeam(env, config.algo.learners, config.seed)
    played = env if wrap is None else wrap(env)
    learner = env_s = 0.0
    steps = 0
    start = time.perf_counter()
    for k in range(n):
        stats = team.play_episode(played, episode_seed(config.seed, k), options={"trial": k})
        learner += stats.learner_s
        env_s += stats.env_s
        steps += stats.steps
    wall = time.perf_counter() - start
    env.close()
    return learner, env_s, steps, wall


class _Recording:
    """The env, with the actions of each step, its reset and step outputs and the agents left after each
    kept in ``log``.

    ``agents`` is copied onto the wrapper: the play loop reads it every step, and a look-up through
    ``__getattr__`` there would count against the learner."""

    def __init__(self, env, log: list):
        self.env, self.log, self.agents = env, log, env.agents

    def __getattr__(self, name):
        return getattr(self.env, name)

    def reset(self, seed=None, options=None):
        out = self.env.reset(seed=seed, options=options)
        self.agents = self.env.agents
        self.log.append((None, out, list(self.agents)))
        return out

    def step(self, actions):
        out = self.env.step(actions)
        self.agents = self.env.agents
        self.log.append((dict(actions), out, list(self.agents)))
        return out


class _Replay:
    """Plays a ``_Recording``'s log back in order, and raises if a step is given other actions than were
    recorded (then the team decides otherwise and the outputs are not its own); with ``sweep_bytes``, adds 1
    to every element of an array that large after each reset and step."""

    def __init__(self, env, log: list, sweep_bytes: int = 0):
        self.env, self.log, self.next, self.agents = env, log, 0, []
        self.sweep = np.zeros(sweep_bytes // 8) if sweep_bytes else None

    def __getattr__(self, name):
        return getattr(self.env, name)

    def _play(self, actions):
        recorded, out, self.agents = self.log[self.next]
        if recorded != actions:
            raise RuntimeError(f"replayed step {self.next}: the team acted {actions}, the recorded run {recorded}")
        self.next += 1
        if self.sweep is not None:
            self.sweep += 1.0
        return out

    def reset(self, seed=None, options=None):
        return self._play(None)

    def step(self, actions):
        return self._play(actions)


def _breakdown(n: int, path: Path = FIG7_MULTI, wrap=None) -> tuple[dict[str, float], dict[str, int], float]:
    """Seconds per part of the learner time, from a second run with timers around the learner's calls
    (held / decided: the compiled env steps that kept the action, and those that also decided, i.e. model
    update, planning, module selection and the next action; resolve: what Python finishes of one (module
    assignment, table growth); open/close: an episode's start and end; records: its per-learner record;
    episode: the held transitions learned at the episode's end, learning by episode; replan: the
    between-episode sweep); the rest is the team's per-step loop. Also the number of calls of
    each (the loop's: env steps), and the run's env time."""
    import mas.play
    from mas.play import KEEP, Play

    clock = time.perf_counter
    spent = dict.fromkeys(("held", "decided", "resolve", "open/close", "records", "episode", "replan"), 0.0)
    calls = dict.fromkeys(spent, 0)
    restore = []

    def timed(owner, attr, key, count=True):
        fn = getattr(owner, attr)
        restore.append((owner, attr, fn))

        def wrapper(*args, **kwargs):
            t = clock()
            out = fn(*args, **kwargs)
            spent[key] += clock() - t
            calls[key] += count
            return out
        setattr(owner, attr, wrapper)

    def timed_step(kernel):
        def step(*args):
            t = clock()
            out = kernel(*args)
            key = "held" if out == KEEP else "decided"
            spent[key] += clock() - t
            calls[key] += 1
            return out
        return step

    restore.append((mas.play, "_STEPS", mas.play._STEPS))   # Play binds a kernel of these per episode
    mas.play._STEPS = tuple(timed_step(kernel) for kernel in mas.play._STEPS)
    timed(Play, "resolve", "resolve")
    timed(Play, "open", "open/close")
    timed(Play, "close", "open/close", count=False)
    timed(Play, "summary", "records")
    timed(ModularAgent, "end_episode", "episode")
    timed(ModularAgent, "replan", "replan")
    try:
        learner, env_s, steps, _ = _train(n, path, wrap)
    finally:
        for owner, attr, fn in restore:
            setattr(owner, attr, fn)
    spent["loop"] = learner - sum(spent.values())
    calls["loop"] = steps
    return spent, calls, env_s


PARTS = (("decided", "step that decided (+ model update, planning, selection, action)"),
         ("held", "step that held (discretise, hold)"), ("resolve", "resolve (assignment, growth: Python)"),
         ("episode", "the episode's held transitions learned (learning by episode)"),
         ("replan", "replan between episodes"), ("open/close", "episode open / close"),
         ("records", "the episode's per-learner record"), ("loop", "the per-step loop"))


# The learner time the target counts: model update + planning + selection (the steps that decided, what Python finished
# of them, the held transitions learned at the episode's end, the replan); the held steps, open/close,
# records and the loop are the rest of the non-env time.
LEARNING = ("decided", "resolve", "episode", "replan")


def learner_fraction(trials: int | None, path: Path = FIG7_MULTI, sweep_mb: float = 8.0) -> None:
    n = trials or load_config(path).trials
    learner, env_s, steps, wall = _train(n, path)
    print(f"learner vs env, {n} trials of {path.stem} (one process):")
    print(f"  env time per trial      {1e3 * env_s / n:8.2f} ms   ({steps / n:.1f} env steps per trial)")
    print(f"  learner time per trial  {1e3 * learner / n:8.2f} ms   (all but env.reset and env.step)")
    print(f"  learner / env           {learner / env_s:8.2%}")
    print(f"  wall                    {wall:8.1f} s")
    parts, calls, parts_env = _breakdown(n, path)
    learning = sum(parts[key] for key in LEARNING)
    print("  a second run with timers around each call:")
    print(f"    model update + planning + selection / env  {learning / parts_env:8.2%}   (target <= 5 %: the steps "
          "that decided, resolve, end_episode, replan; timers included)")
    print(f"    all but env time / env                     {sum(parts.values()) / parts_env:8.2%}")
    print("  where the learner time goes (that run: its share of env time, and per call, timer included; the loop "
          "per env step):")
    for key, label in PARTS:
        print(f"    {label:64s} {parts[key] / parts_env:6.2%} of env   "
              f"{1e6 * parts[key] / max(calls[key], 1):6.2f} us x {calls[key] / n:5.1f} per trial")
    log = []
    _train(n, path, lambda env: _Recording(env, log))
    print("  the same decisions on a third run's recorded env outputs (learner time against the first run's env time):")
    sweep = int(sweep_mb * 2 ** 20)
    for label, swept_bytes in (("replayed, nothing between the learner's calls", 0),
                               (f"replayed, a sweep over {sweep_mb:g} MB after each env step", sweep)):
        again = _train(n, path, lambda env: _Replay(env, log, swept_bytes))[0]
        print(f"    {label:64s} {1e3 * again / n:5.2f} ms per trial   ~{again / env_s:6.2%} of env")
    warm = _breakdown(n, path, lambda env: _Replay(env, log))[0]
    swept = _breakdown(n, path, lambda env: _Replay(env, log, sweep))[0]
    print("  per part, us per trial (timers included): live / replayed warm / replayed with the sweep")
    for key, label in PARTS:
        print(f"    {label:64s} {1e6 * parts[key] / n:6.1f} / {1e6 * warm[key] / n:6.1f} / {1e6 * swept[key] / n:6.1f}")


def fig7_wall(workers: int) -> None:
    from trainers.reproduce import fig7
    from trainers.reproduce.common import run_parallel, train_one

    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(str(fig7.config_path(name)), ["logging.tensorboard=false"], 0, f"{tmp}/{name}")
                for name in fig7.NAMES]
        start = time.perf_counter()
        run_parallel(train_one, jobs, workers)
        wall = time.perf_counter() - start
    print(f"four Fig. 7 runs, one seed each, {workers} processes: {wall:.1f} s   (target <= 120 s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=FIG7_MULTI, help="the learner's run (default: Fig. 7 "
                        "multi-module with schedule)")
    parser.add_argument("--trials", type=int, help="trials of the learner-fraction run (default: the config's)")
    parser.add_argument("--sweep-mb", type=float, default=8.0, help="memory swept after each replayed env step "
                        "(8 MB)")
    parser.add_argument("--workers", type=int, default=2, help="processes for the Fig. 7 wall time (2)")
    parser.add_argument("--skip-fig7", action="store_true", help="only the learner fraction")
    args = parser.parse_args()
    learner_fraction(args.trials, args.config, args.sweep_mb)
    if not args.skip_fig7:
        fig7_wall(args.workers)


if __name__ == "__main__":
    main()
