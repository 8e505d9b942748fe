"""mas._packed: arrays handed to a kernel as one int64 array of addresses and shapes."""
import numpy as np
import pytest
from numba import njit

from mas._packed import KINDS, Packed, b1_2, f8_1, f8_2, f8_3, i8_1, i8_2, u8_1


@njit
def _touch(ctx):
    """Read one element of each slot's view, then write into each (through the views)."""
    a, b, c, d, e, f, g = f8_1(ctx, 0), f8_2(ctx, 1), f8_3(ctx, 2), i8_1(ctx, 3), i8_2(ctx, 4), b1_2(ctx, 5), u8_1(ctx, 6)
    seen = (a[-1], b[-1, -1], c[-1, -1, -1], d[-1], e[-1, -1], f[-1, -1], g[-1], a.shape[0], b.shape[1], c.shape[2])
    a[0], b[0, 1], c[0, 1, 2], d[0], e[1, 0], f[0, 0], g[0] = 1.5, 2.5, 3.5, 7, 8, True, 9
    return seen


def _arrays():
    return [np.arange(3.0), np.arange(6.0).reshape(2, 3), np.arange(24.0).reshape(2, 3, 4),
            np.arange(5, dtype=np.int64), np.arange(4, dtype=np.int64).reshape(2, 2), np.eye(2, dtype=np.bool_),
            np.arange(3, dtype=np.uint64)]


KIND_ORDER = ("f8_1", "f8_2", "f8_3", "i8_1", "i8_2", "b1_2", "u8_1")


def test_views_read_and_write_the_packed_arrays():
    arrays = _arrays()
    packed = Packed(len(arrays))
    packed.put(0, arrays, KIND_ORDER)
    assert _touch(packed.ctx) == (2.0, 5.0, 23.0, 4, 3, True, 2, 3, 3, 4)
    assert (arrays[0][0], arrays[1][0, 1], arrays[2][0, 1, 2], arrays[3][0], arrays[4][1, 0], arrays[5][0, 0],
            arrays[6][0]) == (1.5, 2.5, 3.5, 7, 8, True, 9)
    bigger = np.arange(10.0)                        # a replaced array: its slot is packed again
    packed.put(0, [bigger], ["f8_1"])
    assert _touch(packed.ctx)[0] == 9.0 and _touch(packed.ctx)[7] == 10 and bigger[0] == 1.5


@pytest.mark.parametrize("bad, why", [(np.zeros(3, dtype=np.float32), "float32"), (np.zeros((3, 1)), "(3, 1)"),
                                      (np.zeros(6)[::2], "(3,)"), ([0.0, 1.0], "list")])
def test_put_refuses_an_array_its_slot_cannot_take(bad, why):
    packed = Packed(2)
    packed.put(0, [np.zeros(2)], ["f8_1"])
    before = packed.ctx.copy()
    with pytest.raises(TypeError, match=rf"slot 1 takes a writeable C-contiguous float64 array of 1 dim.*{why}"):
        packed.put(1, [bad], ["f8_1"])
    assert (packed.ctx == before).all()


def test_put_refuses_a_read_only_array():
    frozen = np.zeros(3)
    frozen.flags.writeable = False
    with pytest.raises(TypeError, match="slot 0"):
        Packed(1).put(0, [frozen], ["f8_1"])


def test_every_kind_has_an_accessor():
    import mas._packed as packed
    assert sorted(KINDS) == sorted(KIND_ORDER) and all(callable(getattr(packed, kind)) for kind in KINDS)
