"""Top views of one episode, for TensorBoard's ``train/episode`` image and ``mas watch --strip``.

:class:`EpisodeFrames` draws the env (``render_mode="rgb_array"``) at the episode's start, every ``every``
physics frames and at its end, each with the label the play loop last gave it (the passer's behaviour
or module); :func:`episode_image` tiles up to twelve of them, spread over the episode, and
:func:`write_strip` draws twelve with their labels into a PNG, as the paper's Fig. 14 shows an acquired
behaviour.
"""

from __future__ import annotations

import math

import numpy as np


class EpisodeFrames:
    """Frames of the episode between ``start()`` (right after ``env.reset``: the world is new) and ``stop()``."""

    def __init__(self, env, every: int = 10):
        self.env, self.every = env, every
        self.frames: list[np.ndarray] = []
        self.labels: list[str] = []
        self.current = ""
        self._tick = 0

    def label(self, text: str) -> None:
        """What the frames from now on show being done (until the next label)."""
        self.current = text

    def _take(self) -> None:
        self.frames.append(self.env.render())
        self.labels.append(self.current)

    def _frame(self) -> None:
        self._tick += 1
        if self._tick % self.every == 0:
            self._take()

    def start(self) -> None:
        self._take()
        self.env.world.on_frame = self._frame

    def stop(self) -> None:
        self._take()
        self.env.world.on_frame = None

    def image(self) -> np.ndarray:
        return episode_image(self.frames)


def spread(n: int, count: int = 12) -> list[int]:
    """Indices of ``count`` of ``n`` items spread evenly, first and last included (all if fewer)."""
    return list(range(n)) if n <= count else np.linspace(0, n - 1, count).round().astype(int).tolist()


def episode_image(frames: list, max_frames: int = 12, columns: int = 4, scale: int = 2) -> np.ndarray:
    """Up to ``max_frames`` frames spread over the episode, down-scaled and tiled (H×W×3 uint8)."""
    frames = [frames[i] for i in spread(len(frames), max_frames)]
    tiles = [np.asarray(f)[::scale, ::scale] for f in frames]
    h, w = tiles[0].shape[:2]
    rows = math.ceil(len(tiles) / columns)
    grid = np.full((rows * h, columns * w, 3), 255, dtype=np.uint8)
    for k, t in enumerate(tiles):
        r, c = divmod(k, columns)
        grid[r * h:(r + 1) * h, c * w:(c + 1) * w] = t[..., :3]
    return grid


def log_episode_image(logger, trial: int, experience) -> None:
    """``train/episode`` of a trial whose experience carries an ``image`` (a trial log's shared step)."""
    image = experience.get("image") if isinstance(experience, dict) else None
    if image is not None:
        logger.image("train/episode", image, trial)


def write_strip(views: EpisodeFrames, path, title: str, count: int = 12, columns: int = 4) -> None:
    """``count`` labelled top views spread over one episode, in a grid, as a PNG (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = spread(len(views.frames), count)
    rows = math.ceil(len(picks) / columns)
    h, w = views.frames[0].shape[:2]
    fig, axes = plt.subplots(rows, columns, figsize=(columns * 3.2, rows * 3.2 * h / w + 0.6), dpi=110,
                             squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for n, (ax, i) in enumerate(zip(axes.flat, picks)):
        ax.imshow(views.frames[i])
        ax.set_title(f"{n + 1}: {views.labels[i] or '-'}", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
