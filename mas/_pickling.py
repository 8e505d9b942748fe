"""Compact pickles of the learners' dense tables, which are mostly one value.

A ``ForwardModel`` of the Fig. 7 passer holds 3 x S x A count/sum arrays and the per-(s,a) list heads,
a ``Planner`` its Q/coef/V/U vector, sized for every (s,a) although a run visits few of them: nearly all
zeros (or -1). Distributed training ships the live learners to the workers as one pickle per master
version (``trainers.distributed``), so ``__getstate__`` stores such an array as its shape, dtype, fill
value and the (index, value) pairs that differ from the fill: far smaller, and restored bit for bit
(entries are compared by their bits, so -0.0 and NaN payloads survive).

A worker unpickles a new version every batch. Fresh arrays of that size cost a page fault per 4 KB page
(most of a load's time, and more faults while it plays), so :func:`reusing` lends the memory of the
version it replaces: within it, the arrays unpickled here (:func:`empty`) take a spare
array of their shape and dtype, warm, instead of new memory.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterable, Iterator

import numpy as np

_spare: dict[tuple, list[np.ndarray]] = {}   # (shape, dtype) -> arrays lent by the running ``reusing`` block


class Sparse:
    """A dense array as (shape, dtype, fill, flat indices of the other entries, their values)."""

    __slots__ = ("shape", "dtype", "fill", "index", "values")

    def __init__(self, array: np.ndarray, fill):
        array = np.ascontiguousarray(array)
        self.shape, self.dtype = array.shape, array.dtype
        self.fill = np.array(fill, dtype=array.dtype)
        flat = array.reshape(-1)
        bits = flat.view(f"u{array.dtype.itemsize}")
        self.index = np.flatnonzero(bits != self.fill.view(bits.dtype)).astype(np.int64)
        self.values = flat[self.index]

    def __getstate__(self):
        return self.shape, self.dtype, self.fill, self.index, self.values

    def __setstate__(self, state) -> None:
        self.shape, self.dtype, self.fill, self.index, self.values = state

    def dense(self) -> np.ndarray:
        """The array (new, writable, C-contiguous)."""
        out = empty(self.shape, self.dtype)
        out.fill(self.fill)
        out.reshape(-1)[self.index] = self.values
        return out


def pack(array: np.ndarray, fill) -> "Sparse | np.ndarray":
    """``array`` as ``Sparse`` when that is smaller, else ``array`` itself."""
    sparse = Sparse(array, fill)
    return sparse if sparse.index.nbytes + sparse.values.nbytes < array.nbytes else array


def unpack(packed: "Sparse | np.ndarray") -> np.ndarray:
    return packed.dense() if isinstance(packed, Sparse) else packed


@contextmanager
def reusing(arrays: Iterable[np.ndarray]) -> Iterator[None]:
    """Within the block, :func:`empty` (so every array unpickled here) hands out ``arrays`` whose shape
    and dtype match, before it allocates. Their contents are overwritten: the caller gives the arrays of
    an object it is about to drop (a worker's previous tables) and must not use that object after.
    Only arrays that own C-contiguous, writable memory are lent; one thread at a time (a Ray actor's)."""
    global _spare
    lent: dict[tuple, list[np.ndarray]] = {}
    for a in arrays:
        if a.base is None and a.flags.c_contiguous and a.flags.writeable:
            lent.setdefault((a.shape, a.dtype.str), []).append(a)
    outer, _spare = _spare, lent
    try:
        yield
    finally:
        _spare = outer


def empty(shape, dtype=np.float64) -> np.ndarray:
    """An uninitialized array: a spare one from the running :func:`reusing` block if it has one."""
    spare = _spare.get((tuple(shape), np.dtype(dtype).str)) if _spare else None
    return spare.pop() if spare else np.empty(shape, dtype)
