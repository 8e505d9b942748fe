"""``mas watch``: episodes of a run (its learned policy, greedy) or of a config (random play) as a GIF,
or one greedy episode as a strip of twelve labelled top views (``--strip FILE.png``, the paper's Fig. 14).

The episodes are played by the algorithm's own ``evaluate`` (see :mod:`trainers.evaluate`), so
whatever the run learned is what is shown; every ``every``-th physics frame is drawn off-screen
(top view, the paper's colours) and written with imageio. In a strip each view is labelled with what
the passer was doing: its behaviour (the 5-on-4 gate) or its selected module (the modular learners).
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio

from trainers import registry
from trainers.config import load_config
from trainers.errors import ConfigError
from trainers.games import recording
from trainers.images import EpisodeFrames, write_strip


class FrameRecorder:
    """Collects `env.render()` every `every` physics frames of the envs it is attached to."""

    def __init__(self, every: int = 2, limit: int = 3000):
        self.every, self.limit = every, limit
        self.frames: list = []
        self._count = 0

    def attach(self, env) -> None:
        world_hook = lambda: self._frame(env)  # noqa: E731
        original_reset = env.reset

        def reset(*args, **kwargs):
            out = original_reset(*args, **kwargs)
            env.world.on_frame = world_hook  # the world is rebuilt on reset
            self._count = 0
            if len(self.frames) < self.limit:
                self.frames.append(env.render())
            return out

        env.reset = reset

    def _frame(self, env) -> None:
        self._count += 1
        if self._count % self.every == 0 and len(self.frames) < self.limit:
            self.frames.append(env.render())


def strip(target: str, out: str, seed: int = 0, every: int = 2) -> Path:
    """One greedy evaluation episode of TARGET as twelve labelled top views in a PNG."""
    path = Path(target)
    run_dir = path if path.is_dir() else None
    config = load_config(path / "config.yaml" if run_dir else path)
    algorithm = registry.get_algo(config.algo.name if run_dir else "random")
    result = algorithm.evaluate(config, run_dir, trials=1, epsilon=0.0, restrict={}, seed=seed,
                                views=lambda env: EpisodeFrames(env, every))
    (views,) = result["views"]
    dest = Path(out)
    dest.parent.mkdir(parents=True, exist_ok=True)
    outcome = result["trials"][0]["outcome"]
    write_strip(views, dest, f"{config.game.name} {config.experiment}: one greedy episode ({outcome})")
    print(f"mas watch: 12 of {len(views.frames)} views of one episode ({outcome}) -> {dest}")
    return dest


def watch(target: str, out: str | None, episodes: int = 1, seed: int = 0, every: int = 2) -> Path:
    """Play `episodes` episodes of TARGET (a run folder or a config) and write them to a GIF."""
    path = Path(target)
    run_dir = path if path.is_dir() else None
    config = load_config(path / "config.yaml" if run_dir else path)
    # a bare config: nothing learned yet, show random play of its game
    algorithm = registry.get_algo(config.algo.name if run_dir else "random")
    recorder = FrameRecorder(every=every)
    with recording(recorder):
        result = algorithm.evaluate(config, run_dir, trials=episodes, epsilon=0.0, restrict={}, seed=seed)
    if not recorder.frames:
        raise ConfigError(f"watch: {target} played no frames")
    default = (run_dir / "watch.gif") if run_dir else Path(f"{config.game.name}__{config.experiment}.gif")
    dest = Path(out) if out else default
    dest.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(dest, recorder.frames, duration=every / 30.0, loop=0)
    outcomes = [t["outcome"] for t in result["trials"]]
    print(f"mas watch: {len(recorder.frames)} frames of {episodes} episode(s) ({', '.join(outcomes)}) -> {dest}")
    return dest
