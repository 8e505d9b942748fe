"""Run folders and what goes into them.

A run folder ``<logging.root>/<game>__<experiment>__<seed>__<YYYYmmdd-HHMMSS>`` (or ``--run-dir``) holds

- ``config.yaml``: the resolved config (``mas train`` reads it back as it is);
- ``metrics.jsonl``: one JSON object per finished trial, appended and flushed as the trial finishes;
- ``events.out.tfevents.*``: TensorBoard scalars, tags namespaced ``train/``, ``eval/``, ``perf/``.
"""

from __future__ import annotations

import json
import numbers
import time
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trainers.errors import ConfigError
from trainers.schema import ExperimentConfig, dump_config

OUTCOMES = ("success", "failure", "draw")
TAG_PREFIXES = ("train/", "eval/", "perf/")
WALL_FIELDS = ("wall_s",)  # the only non-deterministic fields a metrics record may carry


def check_run_dir(run_dir: str | Path | None) -> None:
    """Refuse an explicit ``--run-dir`` that is a file or a non-empty folder (before anything is made)."""
    if run_dir is None:
        return
    path = Path(run_dir)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise ConfigError(f"--run-dir {path}: exists and is not an empty folder")


def make_run_dir(config: ExperimentConfig, run_dir: str | Path | None = None) -> Path:
    """Create the run folder (``run_dir`` if given) and write ``config.yaml`` into it."""
    if run_dir is not None:
        check_run_dir(run_dir)
        path = Path(run_dir)
        path.mkdir(parents=True, exist_ok=True)
    else:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        base = Path(config.logging.root) / f"{config.game.name}__{config.experiment}__{config.seed}__{stamp}"
        base.parent.mkdir(parents=True, exist_ok=True)
        path, n = base, 1
        while True:
            try:
                path.mkdir()
                break
            except FileExistsError:
                n += 1
                path = base.with_name(f"{base.name}-{n}")
    (path / "config.yaml").write_text(
        "# Resolved config of this run, written by `mas train`; `mas train` reads it back as it is.\n"
        + dump_config(config), encoding="utf-8")
    return path


class MetricsLogger:
    """Writes ``metrics.jsonl`` (every trial) and TensorBoard scalars (every ``log_every`` trials).

    ``write(record)`` appends one trial's record: numeric fields (nested dicts and lists flattened with ``/``)
    become ``train/<field>`` scalars at step ``record["trial"]``, ``wall_s`` becomes ``perf/wall_s``,
    plus ``train/{success,failure,draw}_rate_50`` (fraction over the last min(50, trials so far)
    trials) and ``perf/episodes_per_s``.
    """

    def __init__(self, run_dir: str | Path, *, tensorboard: bool = True, log_every: int = 1,
                 window: int = 50):
        self.run_dir = Path(run_dir)
        self.log_every = log_every
        self.counts: Counter[str] = Counter()
        self.trials = 0
        self._recent: deque[str] = deque(maxlen=window)
        self._window = window
        self._file = open(self.run_dir / "metrics.jsonl", "a", encoding="utf-8")
        self._writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter  # lazy: torch is slow to import

            self._writer = SummaryWriter(log_dir=str(self.run_dir))
        self._start = time.perf_counter()

    def write(self, record: dict[str, Any], flush: bool = True) -> None:
        """Append one trial's record (``flush=False``: the caller flushes, e.g. once after the
        records of a batch of trials that finished together; ``flush()`` before reading the file)."""
        _check_record(record)
        self._file.write(json.dumps(record, default=_json_default) + "\n")
        if flush:
            self._file.flush()
        self.trials += 1
        self.counts[record["outcome"]] += 1
        self._recent.append(record["outcome"])
        if self.scalars_due:
            step = record["trial"]
            for key, value in _numeric_fields(record):
                if key != "trial":
                    self.scalar(("perf/" if key in WALL_FIELDS else "train/") + key, value, step)
            for outcome in OUTCOMES:
                self.scalar(f"train/{outcome}_rate_{self._window}", self.recent_rate(outcome), step)
            self.scalar("perf/episodes_per_s", self.episodes_per_s(), step)

    def flush(self) -> None:
        self._file.flush()

    @property
    def takes_scalars(self) -> bool:
        """Whether ``scalar`` records anything (TensorBoard on; a logger that keeps them elsewhere says so)."""
        return self._writer is not None

    @property
    def scalars_due(self) -> bool:
        """Whether the trial just written gets TensorBoard scalars (``takes_scalars``, every ``log_every``
        trials): a trial log computes its per-trial scalars only then."""
        return self.takes_scalars and self.trials % self.log_every == 0

    def scalar(self, tag: str, value: float, step: int) -> None:
        """One TensorBoard scalar; ``tag`` must start with train/, eval/ or perf/."""
        if not tag.startswith(TAG_PREFIXES):
            raise ValueError(f"tag {tag!r} must start with one of {TAG_PREFIXES}")
        if self._writer is not None:
            self._writer.add_scalar(tag, float(value), step)

    def image(self, tag: str, image, step: int) -> None:
        """One TensorBoard image (uint8 H×W×3); ``tag`` must start with train/, eval/ or perf/."""
        if not tag.startswith(TAG_PREFIXES):
            raise ValueError(f"tag {tag!r} must start with one of {TAG_PREFIXES}")
        if self._writer is not None:
            self._writer.add_image(tag, image, step, dataformats="HWC")

    def recent_rate(self, outcome: str = "success") -> float:
        """Fraction of ``outcome`` over the last min(window, trials so far) trials."""
        return self._recent.count(outcome) / len(self._recent) if self._recent else 0.0

    def episodes_per_s(self) -> float:
        return self.trials / max(time.perf_counter() - self._start, 1e-9)

    def summary(self) -> str:
        rates = ", ".join(f"{o} {self.counts[o] / max(self.trials, 1):.1%}" for o in OUTCOMES)
        return f"{self.trials} trials: {rates}"

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> MetricsLogger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _check_record(record: dict[str, Any]) -> None:
    trial, outcome, passes = (record.get(k) for k in ("trial", "outcome", "passes"))
    if not _is_int(trial) or trial < 0:
        raise ValueError(f"metrics record needs a 0-based int 'trial', got {trial!r}")
    if outcome not in OUTCOMES:
        raise ValueError(f"metrics record needs 'outcome' in {OUTCOMES}, got {outcome!r}")
    if not _is_int(passes):
        raise ValueError(f"metrics record needs an int 'passes', got {passes!r}")


def _is_int(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _numeric_fields(record: dict[str, Any], prefix: str = ""):
    """(tag, value) of every number in ``record``: nested dicts and lists flattened with ``/``
    (``{"passer_0": {"reliability": [0.9, 0.1]}}`` -> ``passer_0/reliability/0``, ``.../1``)."""
    items = record.items() if isinstance(record, dict) else enumerate(record)
    for key, value in items:
        if isinstance(value, (dict, list, tuple)):
            yield from _numeric_fields(value, f"{prefix}{key}/")
        elif isinstance(value, numbers.Real):
            yield f"{prefix}{key}", float(value)


def _json_default(value: Any) -> Any:
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return value.tolist()
    raise TypeError(f"metrics value {value!r} ({type(value).__name__}) is not JSON serialisable")


@dataclass(frozen=True)
class RunContext:
    """Where a run writes: its folder (``config.yaml`` already in it) and its logger."""

    run_dir: Path
    logger: MetricsLogger
