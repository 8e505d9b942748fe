"""Periodic, atomic, versioned checkpoints of a training run, and resuming from them.

Layout: ``RUN_DIR/checkpoints/ckpt-<trials:09d>.mas``, written with :func:`mas.save` (a temporary file
in the same folder, fsynced, then ``os.replace``: a crash leaves the old or the new file, never half of
one; the SHA-256 in the header catches truncation and bit rot on load). The last ``keep`` (2) are kept;
older ones are deleted only after the new one is in place, so a failed write never costs the previous
good checkpoint. Payload (a plain dict, ``format: mas-checkpoint``, ``version: 1``):

- ``trials``: trials 0..trials-1 are in the tables and in ``metrics.jsonl``; the run resumes at ``trials``;
- ``learners``: the master's ``export()`` (``TabularTeam.export()`` for modular, the team gate's
  snapshot for gate);
- ``rng``: the in-process team's action-RNG state (``bit_generator.state``; None for Ray runs and for
  the gate, whose per-trial streams need no state);
- ``trial_log``: the state of the algorithm's per-trial logging (the gate's ``train/*_rate`` windows;
  None for modular);
- ``metrics_offset``: byte size of ``metrics.jsonl`` after trial ``trials - 1`` (resume truncates to it,
  so every trial appears exactly once), ``logger``: outcome counts and the success window;
- ``config``: the resolved config (YAML text), ``options``: the distributed options, ``mode``;
- ``schedule``: on Ray, ``{"batch", "lag", "batches"}`` (the schedule and the index of the next batch),
  ``published``: ``[[version, snapshot], ...]``, the master versions the next batches are played on
  (plain ``export()`` snapshots); both None in process, absent in checkpoints made before them.
"""

from __future__ import annotations

import os
import re
from collections import Counter
from pathlib import Path
from typing import Any, Optional

import mas
from trainers.errors import ConfigError

FORMAT = "mas-checkpoint"
VERSION = 1
FOLDER = "checkpoints"
_NAME = re.compile(r"^ckpt-(\d{9})\.mas$")


class CheckpointError(ConfigError, ValueError):
    """A checkpoint is corrupt or of another format/version; the message names the file (``mas`` exits 2)."""


def checkpoint_dir(run_dir: str | Path) -> Path:
    return Path(run_dir) / FOLDER


def list_checkpoints(run_dir: str | Path) -> list[Path]:
    """Checkpoint files of a run, oldest first (temporary files of an interrupted write are ignored)."""
    folder = checkpoint_dir(run_dir)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if _NAME.match(p.name))


def save_checkpoint(run_dir: str | Path, payload: dict[str, Any], keep: int = 2) -> Path:
    """Write ``payload`` as the checkpoint of ``payload["trials"]`` trials; prune to the last ``keep``."""
    folder = checkpoint_dir(run_dir)
    folder.mkdir(exist_ok=True)
    path = folder / f"ckpt-{int(payload['trials']):09d}.mas"
    mas.save({"format": FORMAT, "version": VERSION, **payload}, path)  # temp + fsync + os.replace
    for old in list_checkpoints(run_dir)[:-max(keep, 1)]:
        old.unlink(missing_ok=True)
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read one checkpoint file; ``CheckpointError`` naming it if it is unusable."""
    path = Path(path)
    try:
        doc = mas.load(path)
    except mas.CorruptSnapshotError as err:
        raise CheckpointError(f"checkpoint {path} is corrupt: {err}") from None
    except OSError as err:
        raise CheckpointError(f"checkpoint {path}: cannot read: {err.strerror}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a {FORMAT} file")
    if doc.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path}: unsupported {FORMAT} version {doc.get('version')!r} "
                              f"(this build reads {VERSION})")
    return doc


def latest_checkpoint(run_dir: str | Path) -> Optional[dict[str, Any]]:
    """The newest checkpoint of ``run_dir`` (None if it has none).

    A corrupt newest checkpoint is an error (it names the file and the previous, intact one to fall back
    on by removing the bad file): silently training on from older tables would hide the disk problem.
    """
    files = list_checkpoints(run_dir)
    if not files:
        return None
    try:
        return load_checkpoint(files[-1])
    except CheckpointError as err:
        hint = ""
        if len(files) > 1:
            hint = f"; the previous checkpoint {files[-2]} is kept: remove {files[-1].name} to resume from it"
        raise CheckpointError(f"{err}{hint}") from None


def is_complete(run_dir: str | Path, trials: int) -> bool:
    """Whether the run folder's newest checkpoint is of all ``trials`` trials (the run finished)."""
    state = latest_checkpoint(run_dir)
    return state is not None and int(state["trials"]) >= trials


def metrics_path(run_dir: str | Path) -> Path:
    return Path(run_dir) / "metrics.jsonl"


def metrics_offset(run_dir: str | Path) -> int:
    path = metrics_path(run_dir)
    return path.stat().st_size if path.exists() else 0


def logger_state(logger) -> dict[str, Any]:
    return {"counts": dict(logger.counts), "recent": list(logger._recent), "trials": logger.trials}


def restore_logger(logger, state: dict[str, Any]) -> None:
    """Continue the logger's counts and success window from a checkpoint (its file is already truncated)."""
    logger.counts = Counter(state["counts"])
    logger._recent.clear()
    logger._recent.extend(state["recent"])
    logger.trials = int(state["trials"])


def truncate_metrics(run_dir: str | Path, offset: int) -> None:
    """Cut ``metrics.jsonl`` back to ``offset`` bytes (records of trials after the checkpoint go).

    Safe while a ``MetricsLogger`` holds the file open: it appends (``O_APPEND``) and flushes each record.
    """
    path = metrics_path(run_dir)
    size = path.stat().st_size if path.exists() else 0
    if size < offset:
        raise CheckpointError(f"{path}: {size} bytes, shorter than the checkpoint's metrics offset {offset}")
    if size > offset:
        os.truncate(path, offset)
