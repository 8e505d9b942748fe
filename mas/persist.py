"""Versioned, atomic, integrity-checked files for learned-table snapshots.

File layout: the 8-byte magic ``b"MASTABLE"``, the 32-byte SHA-256 of the body, then the body: a
pickle (protocol 4) of ``{"format": "mas-table", "version": 1, "payload": snapshot}``.  The hash
catches truncation and bit rot that a pickle alone would load silently (a flipped byte inside an
array).  Unpickling is restricted to plain containers, scalars and numpy arrays, so loading a
table received from another machine cannot execute code.  ``save`` writes a temporary file in the
target's directory, fsyncs it and ``os.replace``s it over the target: a crash leaves either the old
or the new file, never a half-written one.
"""
from __future__ import annotations

import hashlib
import io
import os
import pickle
import tempfile

import numpy as np

FORMAT = "mas-table"
VERSION = 1
MAGIC = b"MASTABLE"
_DIGEST = 32
_ALLOWED_GLOBALS = {
    ("numpy", "ndarray"), ("numpy", "dtype"),
    ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"), ("numpy.core.multiarray", "scalar"),
    ("numpy._core.numeric", "_frombuffer"), ("numpy.core.numeric", "_frombuffer"),
}


class CorruptSnapshotError(ValueError):
    """A snapshot file is truncated, corrupted, of another format or of an unsupported version."""


class _PlainUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if (module, name) not in _ALLOWED_GLOBALS:
            raise pickle.UnpicklingError(f"forbidden global {module}.{name}")
        return super().find_class(module, name)


def _check_plain(obj, where: str = "snapshot") -> None:
    """Reject anything but dicts (str keys), lists, tuples, str, numbers, bool, None, numeric arrays."""
    if obj is None or isinstance(obj, (bool, int, float, str, np.integer, np.floating, np.bool_)):
        return
    if isinstance(obj, np.ndarray):
        if obj.dtype.hasobject:
            raise TypeError(f"{where}: object arrays are not allowed in a snapshot")
        return
    if isinstance(obj, dict):
        for k, v in obj.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: dict key {k!r} is not a str")
            _check_plain(v, f"{where}.{k}")
        return
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_plain(v, f"{where}[{i}]")
        return
    raise TypeError(f"{where}: {type(obj).__name__} is not a plain snapshot type")


def save(snapshot: dict, path) -> None:
    """Atomically write ``snapshot`` (an ``export()`` dict) to ``path``."""
    _check_plain(snapshot)
    body = pickle.dumps({"format": FORMAT, "version": VERSION, "payload": snapshot}, protocol=4)
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-" + os.path.basename(path) + "-", dir=directory)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(MAGIC + hashlib.sha256(body).digest())
            f.write(body)                  # apart: no copy of a body of megabytes
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    try:                                   # make the rename itself durable (POSIX)
        dir_fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)


def load(path) -> dict:
    """Read a file written by ``save`` and return its snapshot; ``CorruptSnapshotError`` if unusable."""
    path = os.fspath(path)
    with open(path, "rb") as f:
        data = f.read()
    head = len(MAGIC) + _DIGEST
    if len(data) < head or not data.startswith(MAGIC):
        raise CorruptSnapshotError(f"{path}: not a {FORMAT} file (bad or missing header)")
    body = data[head:]
    if hashlib.sha256(body).digest() != data[len(MAGIC):head]:
        raise CorruptSnapshotError(f"{path}: checksum mismatch (truncated or corrupted file)")
    try:
        doc = _PlainUnpickler(io.BytesIO(body)).load()
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means an unusable file
        raise CorruptSnapshotError(f"{path}: unreadable body ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CorruptSnapshotError(f"{path}: not a {FORMAT} document")
    if doc.get("version") != VERSION:
        raise CorruptSnapshotError(f"{path}: unsupported {FORMAT} version {doc.get('version')!r} "
                                   f"(this build reads version {VERSION})")
    return doc["payload"]
