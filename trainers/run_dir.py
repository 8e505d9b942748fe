"""Run folders and what goes into them.

A run folder ``<logging.root>/<game>__<experiment>__<seed>__<YYYYmmdd-HHMMSS>`` (or ``--run-dir``) holds

- ``config.yaml``: the resolved config (``mas train`` reads it back as it is);
- ``metrics.jsonl``: one JSON object per finished trial, appended and flushed as the trial finishes;
- ``events.out.tfevents.*``: TensorBoard scalars and images, tags namespaced ``train/``, ``eval/``, ``perf/``.
"""

from __future__ import annotations

import io
import itertools
import json
import numbers
import os
import socket
import threading
import time
from collections import Counter, deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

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

    Scalars logged one after another at one step (a trial's, then its trial log's) are one event, a
    ``Summary`` with a value per tag: TensorBoard reads it as one event per scalar, at a fraction of the
    cost. The event file is flushed every ``flush_secs`` seconds and by ``flush()``, so a run that dies
    loses only its last moments; ``close`` writes and flushes everything.
    """

    def __init__(self, run_dir: str | Path, *, tensorboard: bool = True, log_every: int = 1,
                 window: int = 50, flush_secs: float = 2.0):
        self.run_dir = Path(run_dir)
        self.log_every = log_every
        self.counts: Counter[str] = Counter()
        self.trials = 0
        self._recent: deque[str] = deque(maxlen=window)
        self._window = window
        self._file = open(self.run_dir / "metrics.jsonl", "a", encoding="utf-8")
        self._events = _EventFile(self.run_dir, flush_secs) if tensorboard else None
        self._step: int | None = None   # the step of the scalars in _values, not yet an event
        self._wall = 0.0
        self._values: list = []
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
        """``metrics.jsonl`` and the event file (the scalars logged so far included) to the OS."""
        self._file.flush()
        if self._events is not None:
            self._emit_scalars()
            self._events.flush()

    @property
    def takes_scalars(self) -> bool:
        """Whether ``scalar`` records anything (TensorBoard on; a logger that keeps them elsewhere says so)."""
        return self._events is not None

    @property
    def scalars_due(self) -> bool:
        """Whether the trial just written gets TensorBoard scalars (``takes_scalars``, every ``log_every``
        trials): a trial log computes its per-trial scalars only then."""
        return self.takes_scalars and self.trials % self.log_every == 0

    def scalar(self, tag: str, value: float, step: int) -> None:
        """One TensorBoard scalar; ``tag`` must start with train/, eval/ or perf/."""
        if not tag.startswith(TAG_PREFIXES):
            raise ValueError(f"tag {tag!r} must start with one of {TAG_PREFIXES}")
        if self._events is not None:
            if step != self._step:
                self._emit_scalars()
                self._step, self._wall = step, time.time()
            self._values.append(self._events.Value(tag=tag, simple_value=float(value)))

    def image(self, tag: str, image, step: int) -> None:
        """One TensorBoard image (uint8 H×W×3); ``tag`` must start with train/, eval/ or perf/."""
        if not tag.startswith(TAG_PREFIXES):
            raise ValueError(f"tag {tag!r} must start with one of {TAG_PREFIXES}")
        if self._events is not None:
            self._emit_scalars()
            self._events.image(tag, image, step)

    def hparams(self, params: dict[str, Any], metrics: dict[str, float], step: int = 0) -> None:
        """This run's config values against its results, for TensorBoard's HPARAMS view (a run folder is one
        session): ``params`` (name -> bool, int, float or str) as the session's values and the experiment's
        columns, ``metrics`` (tag -> value) as its metrics, each also a scalar at ``step``."""
        for tag in metrics:
            if not tag.startswith(TAG_PREFIXES):
                raise ValueError(f"metric tag {tag!r} must start with one of {TAG_PREFIXES}")
        if self._events is None:
            return
        from tensorboard.plugins.hparams import summary_v2 as hp

        experiment = hp.hparams_config_pb([hp.HParam(name) for name in params], [hp.Metric(tag) for tag in metrics])
        session = hp.hparams_pb(dict(params))
        self._emit_scalars()
        self._events.summary(step, experiment.value)
        self._events.summary(step, session.value)
        for tag, value in metrics.items():
            self.scalar(tag, value, step)

    def _emit_scalars(self) -> None:
        if self._values:
            values, self._values = self._values, []
            self._events.summary(self._step, values, self._wall)
        self._step = None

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
        events = self._events
        if events is not None:
            try:
                self._emit_scalars()
            finally:
                self._events = None
                events.close()

    def __enter__(self) -> MetricsLogger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_EVENT_FILES = itertools.count()  # a process's event files in one second of one folder get their own names


class _EventFile:
    """One TensorBoard event file, written in the logging thread: tensorboard's ``Event`` protos framed by its
    ``RecordWriter`` (length and masked CRC32Cs), the file named and begun (``file_version``) as its
    ``EventFileWriter`` does. (That one hands each event to a thread which computes the CRCs in Python:
    the same work, plus a hand-off of the GIL per event.) PNGs are encoded on a thread of their own
    (Pillow lets go of the GIL while it filters and compresses) and written, in order, once done. A thread
    flushes the file to the OS every ``flush_secs``."""

    def __init__(self, folder: Path, flush_secs: float):
        from tensorboard.compat.proto.event_pb2 import Event
        from tensorboard.compat.proto.summary_pb2 import Summary
        from tensorboard.summary.writer.record_writer import RecordWriter

        self._Event, self._Summary, self.Value = Event, Summary, Summary.Value
        name = f"{int(time.time()):010d}.{socket.gethostname()}.{os.getpid()}.{next(_EVENT_FILES)}"
        self._file = open(folder / f"events.out.tfevents.{name}", "wb")
        self._records = RecordWriter(self._file)
        self._images: deque[Future] = deque()  # serialized image events, in the order logged
        self._encoder: ThreadPoolExecutor | None = None
        self._write(Event(wall_time=time.time(), file_version="brain.Event:2").SerializeToString())
        self.flush()
        self._closing = threading.Event()
        self._flusher = threading.Thread(target=self._flush_every, args=(flush_secs,), name="event-file-flush",
                                         daemon=True)
        self._flusher.start()

    def summary(self, step: int, values, wall: float | None = None) -> None:
        event = self._Event(wall_time=time.time() if wall is None else wall, step=step,
                            summary=self._Summary(value=values))
        self._write(event.SerializeToString())

    def image(self, tag: str, image, step: int) -> None:
        pixels = np.array(image)  # a copy: the caller may draw the next picture into its array
        if pixels.ndim != 3 or pixels.shape[2] not in (1, 3, 4):
            raise ValueError(f"image {tag!r}: H×W×C with 1, 3 or 4 channels expected, got shape {pixels.shape}")
        if self._encoder is None:
            self._encoder = ThreadPoolExecutor(max_workers=1, thread_name_prefix="png")
        self._images.append(self._encoder.submit(self._image_event, tag, pixels, step, time.time()))

    def _image_event(self, tag: str, pixels: np.ndarray, step: int, wall: float) -> bytes:
        value = _image_value(self._Summary, tag, pixels)
        return self._Event(wall_time=wall, step=step, summary=self._Summary(value=[value])).SerializeToString()

    def _write(self, data: bytes) -> None:
        self._write_images()
        self._records.write(data)

    def _write_images(self, wait: bool = False) -> None:
        while self._images and (wait or self._images[0].done()):
            self._records.write(self._images.popleft().result())

    def flush(self) -> None:
        self._write_images()
        self._file.flush()

    def _flush_every(self, seconds: float) -> None:
        while not self._closing.wait(seconds):
            self._file.flush()  # the buffered file takes a lock: a record is never split

    def close(self) -> None:
        try:
            self._write_images(wait=True)
        finally:
            self._closing.set()
            self._flusher.join()
            if self._encoder is not None:
                self._encoder.shutdown(wait=True, cancel_futures=True)
            self._file.close()


def _image_value(Summary, tag: str, pixels: np.ndarray):
    """A ``Summary.Value`` holding ``pixels`` (H×W×C) as a PNG, the picture ``SummaryWriter.add_image`` makes
    of them (``dataformats="HWC"``: uint8 as they are, any other dtype scaled by 255; one channel as grey RGB)."""
    from PIL import Image

    if pixels.dtype != np.uint8:
        pixels = (pixels.astype(np.float32) * 255).clip(0, 255).astype(np.uint8)
    if pixels.shape[2] == 1:
        pixels = np.repeat(pixels, 3, axis=2)
    height, width, channels = pixels.shape
    png = io.BytesIO()
    Image.fromarray(pixels).save(png, format="PNG")
    return Summary.Value(tag=tag, image=Summary.Image(height=height, width=width, colorspace=channels,
                                                      encoded_image_string=png.getvalue()))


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


def hparams_of(config: ExperimentConfig) -> dict[str, Any]:
    """A config as hparams: its keys flattened with ``.``; lists, empty dicts and other values that are
    not a number, str or bool as their JSON text."""
    out: dict[str, Any] = {}

    def walk(value: Any, key: str) -> None:
        if isinstance(value, dict) and value:
            for k, v in value.items():
                walk(v, f"{key}.{k}" if key else k)
        else:
            out[key] = value if isinstance(value, (bool, int, float, str)) else json.dumps(value)

    walk(config.model_dump(mode="json"), "")
    return out


def log_final(logger: MetricsLogger, config: ExperimentConfig) -> None:
    """At the end of a training run: its config against its final success (``train/final_success``:
    the logger's success window) in TensorBoard's hparams plugin."""
    logger.hparams(hparams_of(config), {"train/final_success": logger.recent_rate("success")},
                   step=max(logger.trials - 1, 0))


@dataclass(frozen=True)
class RunContext:
    """Where a run writes: its folder (``config.yaml`` already in it) and its logger."""

    run_dir: Path
    logger: MetricsLogger
