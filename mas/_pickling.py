"""Compact pickles of the learners' dense tables, which are mostly one value.

A ``ForwardModel`` of the Fig. 7 passer holds 3 x S x A count/sum arrays and the per-(s,a) list heads,
a ``Planner`` its Q/coef/V/U vector, sized for every (s,a) although a run visits ~15 % of them: ~2.4 MB
per module, nearly all zeros (or -1). Distributed training ships the live learners to the workers as
one pickle per master version (``trainers.distributed``), so ``__getstate__`` stores such an array as
its shape, dtype, fill value and the (index, value) pairs that differ from the fill: ~10x smaller, and
restored bit for bit (entries are compared by their bits, so -0.0 and NaN payloads survive).
"""
from __future__ import annotations

import numpy as np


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
        out = np.full(self.shape, self.fill, dtype=self.dtype)
        out.reshape(-1)[self.index] = self.values
        return out


def pack(array: np.ndarray, fill) -> "Sparse | np.ndarray":
    """``array`` as ``Sparse`` when that is smaller, else ``array`` itself."""
    sparse = Sparse(array, fill)
    return sparse if sparse.index.nbytes + sparse.values.nbytes < array.nbytes else array


def unpack(packed: "Sparse | np.ndarray") -> np.ndarray:
    return packed.dense() if isinstance(packed, Sparse) else packed
