"""Many arrays handed to a compiled kernel as one: an int64 array of (address, shape) slots.

numba types and unboxes every array argument on every call, and arrays inside a tuple are typed in
Python, which costs most with the CPU caches cold between two env steps. The play loop's kernel
(``mas.play``), called on every env step, needs ~30 arrays. ``Packed`` writes each array's address and
shape once (again only for an array that was replaced), and the kernel takes that one int64 array and
rebuilds its views (``f8_1(ctx, j)``: the float64 vector of slot j, ...), which costs nothing.

The views do not own their memory: whoever packs must hold the arrays (``Packed`` does) and pack
again before a kernel runs on a slot whose array was replaced. ``Packed.put`` refuses an array of
another dtype or number of dimensions than its slot's kind, or one not C-contiguous and writeable.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic

SLOT = 4                              # int64s per slot: the address, then up to three dimensions

KINDS = {"f8_1": (np.float64, 1), "f8_2": (np.float64, 2), "f8_3": (np.float64, 3), "i8_1": (np.int64, 1),
         "i8_2": (np.int64, 2), "b1_2": (np.bool_, 2), "u8_1": (np.uint64, 1)}


@intrinsic
def _pointer(typingctx, address):
    """int64 -> void*."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.voidptr))
    return types.voidptr(types.int64), codegen


# One view per kind: carray needs the dtype and the number of dimensions when it is compiled. Each has
# one explicit signature, compiled (or loaded from numba's on-disk cache) at import: called with a
# constant slot, numba would otherwise compile a version per constant, and processes compiling such
# versions in different orders can overwrite each other's cache entries.
@njit("float64[::1](int64[::1], int64)", cache=True)
def f8_1(ctx, j):
    return carray(_pointer(ctx[SLOT * j]), (ctx[SLOT * j + 1],), np.float64)


@njit("float64[:, ::1](int64[::1], int64)", cache=True)
def f8_2(ctx, j):
    return carray(_pointer(ctx[SLOT * j]), (ctx[SLOT * j + 1], ctx[SLOT * j + 2]), np.float64)


@njit("float64[:, :, ::1](int64[::1], int64)", cache=True)
def f8_3(ctx, j):
    return carray(_pointer(ctx[SLOT * j]), (ctx[SLOT * j + 1], ctx[SLOT * j + 2], ctx[SLOT * j + 3]), np.float64)


@njit("int64[::1](int64[::1], int64)", cache=True)
def i8_1(ctx, j):
    return carray(_pointer(ctx[SLOT * j]), (ctx[SLOT * j + 1],), np.int64)


@njit("int64[:, ::1](int64[::1], int64)", cache=True)
def i8_2(ctx, j):
    return carray(_pointer(ctx[SLOT * j]), (ctx[SLOT * j + 1], ctx[SLOT * j + 2]), np.int64)


@njit("boolean[:, ::1](int64[::1], int64)", cache=True)
def b1_2(ctx, j):
    return carray(_pointer(ctx[SLOT * j]), (ctx[SLOT * j + 1], ctx[SLOT * j + 2]), np.bool_)


@njit("uint64[::1](int64[::1], int64)", cache=True)
def u8_1(ctx, j):
    return carray(_pointer(ctx[SLOT * j]), (ctx[SLOT * j + 1],), np.uint64)


class Packed:
    """``slots`` arrays as ``ctx`` (int64, ``SLOT`` per slot) for the accessors above; holds them."""

    def __init__(self, slots: int):
        self.ctx = np.zeros(SLOT * slots, dtype=np.int64)
        self._held: list = [None] * slots

    def put(self, start: int, arrays: Sequence[np.ndarray], kinds: Sequence[str]) -> None:
        """Slots ``start``, ``start + 1``, ... hold ``arrays``, each of its kind (a ``KINDS`` key); an
        array already held there is not looked at again (arrays are replaced, not reshaped, here)."""
        held, ctx = self._held, self.ctx
        for j, (a, kind) in enumerate(zip(arrays, kinds), start):
            if a is held[j]:
                continue
            dtype, ndim = KINDS[kind]
            if not (isinstance(a, np.ndarray) and a.dtype == dtype and a.ndim == ndim and a.flags.c_contiguous
                    and a.flags.writeable):
                raise TypeError(f"slot {j} takes a writeable C-contiguous {np.dtype(dtype).name} array of "
                                f"{ndim} dimensions, got {getattr(a, 'dtype', type(a).__name__)} "
                                f"{getattr(a, 'shape', '')}")
            b = SLOT * j
            ctx[b] = a.ctypes.data
            ctx[b + 1:b + 1 + ndim] = a.shape
            held[j] = a
