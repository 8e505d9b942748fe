"""Shared checks for the plain-dict snapshots that every learned object exports.

A snapshot is a dict with a ``kind`` tag plus the table shape; checking both before
touching any array gives one clear error instead of a numpy broadcast failure later.
"""
from __future__ import annotations

from typing import Any


def expect(snapshot: Any, kind: str, **shape: int) -> dict:
    """Return ``snapshot`` if it is a ``kind`` snapshot whose shape fields equal ``shape``."""
    if not isinstance(snapshot, dict):
        raise TypeError(f"expected a {kind} snapshot dict, got {type(snapshot).__name__}")
    if snapshot.get("kind") != kind:
        raise ValueError(f"expected a {kind} snapshot, got kind={snapshot.get('kind')!r}")
    for name, want in shape.items():
        got = snapshot.get(name)
        if got != want:
            raise ValueError(f"{kind} snapshot has {name}={got!r}, expected {want!r}")
    return snapshot


def check_index(value: int, size: int, name: str) -> int:
    """``int(value)`` if ``0 <= value < size``; IndexError naming the argument otherwise."""
    i = int(value)
    if not 0 <= i < size:
        raise IndexError(f"{name}={value!r} out of range [0, {size})")
    return i
