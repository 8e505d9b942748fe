"""NumPy's PCG64 draws inside compiled code: ``Generator.random()`` and ``Generator.integers(n)``.

The play loop acts inside one compiled call per env step (``mas.play``), and passing a
``numpy.random.Generator`` into numba costs far more than the draws themselves. So the generator's
state travels as six uint64 (``state_of``: the 128-bit LCG state and increment, high words first, then
``has_uint32`` and ``uinteger``, the 32-bit half it keeps for the next 32-bit draw), the kernels below
advance it exactly as NumPy does, and ``restore`` writes it back: the stream is the Generator's own,
draw for draw (``tests/test_rng.py`` checks it against NumPy).

- ``next64``: the PCG64 step (state = state * M + inc mod 2**128) and its XSL-RR output of the new state.
- ``random``: ``(next64 >> 11) * 2**-53``, NumPy's ``next_double``.
- ``integers(n)``, 1 <= n <= 2**32: NumPy's default int64 path for a 32-bit range, Lemire's bounded
  draw on 32-bit outputs (``buffered_bounded_lemire_uint32``), which use half a 64-bit output each.

``ArrayRNG`` offers ``random()`` and ``integers(n)`` over such a state for the Python paths that share it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

_MASK64 = (1 << 64) - 1


@njit(cache=True)
def _mulhi(a, b):
    """High 64 bits of the 128-bit product of two uint64."""
    m32, s32 = np.uint64(0xFFFFFFFF), np.uint64(32)
    a_lo, a_hi = a & m32, a >> s32
    b_lo, b_hi = b & m32, b >> s32
    lolo, lohi, hilo = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo
    cross = (lolo >> s32) + (hilo & m32) + lohi
    return a_hi * b_hi + (hilo >> s32) + (cross >> s32)


@njit(cache=True)
def next64(st):
    """One PCG64 output (NumPy's ``pcg64_next64``), advancing ``st``."""
    mul_lo, mul_hi = np.uint64(4865540595714422341), np.uint64(2549297995355413924)
    hi, lo = st[0], st[1]
    prod_lo = lo * mul_lo
    prod_hi = _mulhi(lo, mul_lo) + hi * mul_lo + lo * mul_hi
    new_lo = prod_lo + st[3]
    new_hi = prod_hi + st[2] + (np.uint64(1) if new_lo < prod_lo else np.uint64(0))
    st[0], st[1] = new_hi, new_lo
    x = new_hi ^ new_lo
    rot = new_hi >> np.uint64(58)
    return (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))


@njit(cache=True)
def random(st):
    """``Generator.random()``: a float64 in [0, 1)."""
    return float(next64(st) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _next32(st):
    if st[4] != 0:
        st[4] = np.uint64(0)
        return st[5]
    x = next64(st)
    st[4] = np.uint64(1)
    st[5] = x >> np.uint64(32)
    return x & np.uint64(0xFFFFFFFF)


@njit(cache=True)
def integers(st, n):
    """``Generator.integers(n)`` for 1 <= n <= 2**32: uniform in [0, n)."""
    rng = np.uint64(n - 1)
    if rng == np.uint64(0):
        return np.int64(0)
    m32 = np.uint64(0xFFFFFFFF)
    excl = rng + np.uint64(1)
    m = _next32(st) * excl
    if (m & m32) < excl:
        threshold = (m32 - rng) % excl
        while (m & m32) < threshold:
            m = _next32(st) * excl
    return np.int64(m >> np.uint64(32))   # (an int64: numba would unify uint64 with int64 as a float)


def state_of(generator: np.random.Generator, out: np.ndarray | None = None) -> np.ndarray:
    """The generator's PCG64 state as six uint64 (into ``out`` if given)."""
    if not isinstance(generator.bit_generator, np.random.PCG64):
        raise TypeError("need a PCG64 generator (numpy.random.default_rng), got "
                        f"{type(generator.bit_generator).__name__}")
    s = generator.bit_generator.state
    state, inc = s["state"]["state"], s["state"]["inc"]
    out = np.zeros(6, dtype=np.uint64) if out is None else out
    out[:] = (state >> 64, state & _MASK64, inc >> 64, inc & _MASK64, s["has_uint32"], s["uinteger"])
    return out


def restore(state: np.ndarray, generator: np.random.Generator) -> None:
    """Set the generator to a state of ``state_of`` (advanced by the kernels)."""
    hi, lo, inc_hi, inc_lo, has, half = (int(x) for x in state)
    generator.bit_generator.state = {"bit_generator": "PCG64", "state": {"state": (hi << 64) | lo,
                                     "inc": (inc_hi << 64) | inc_lo}, "has_uint32": has, "uinteger": half}


class ArrayRNG:
    """``random()`` and ``integers(n)`` drawing from a state of ``state_of`` (the Python paths' view of it)."""

    __slots__ = ("state",)

    def __init__(self, state: np.ndarray):
        self.state = state

    def random(self) -> float:
        return random(self.state)

    def integers(self, n: int) -> int:
        if not 1 <= n <= 1 << 32:
            raise ValueError(f"integers(n) needs 1 <= n <= 2**32, got {n}")
        return integers(self.state, int(n))
