"""mas._rng: the compiled PCG64 draws are NumPy's Generator's own, draw for draw, and its state travels
to and from the Generator exactly."""
import numpy as np
import pytest

from mas import _rng


@pytest.mark.parametrize("warm_up", [0, 1])
def test_compiled_draws_equal_the_generators(warm_up):
    """Interleaved random() and integers(n) over ranges that take one, two or many 32-bit draws (the
    rejection branch), from a state with or without the buffered 32-bit half."""
    gen, ref = np.random.default_rng(2024), np.random.default_rng(2024)
    for g in (gen, ref):
        for _ in range(warm_up):
            g.integers(5)                      # leaves has_uint32 = 1
    state = _rng.state_of(gen)
    assert int(state[4]) == warm_up
    script = np.random.default_rng(7)
    sizes = [1, 2, 3, 5, 27, 1000, 7919, 2**31, 2**31 + 1, 3 * 2**30, 2**32 - 1, 2**32]
    for i in range(60_000):
        if script.random() < 0.4:
            assert _rng.random(state) == ref.random(), i
        else:
            n = sizes[int(script.integers(len(sizes)))]
            assert _rng.integers(state, n) == ref.integers(n), (i, n)
    _rng.restore(state, gen)
    assert gen.bit_generator.state == ref.bit_generator.state
    assert [gen.random(), gen.integers(27)] == [ref.random(), ref.integers(27)]


def test_array_rng_and_state_round_trip():
    gen = np.random.default_rng(5)
    state = _rng.state_of(gen, np.zeros(6, dtype=np.uint64))
    saved = gen.bit_generator.state
    view = _rng.ArrayRNG(state)
    draws = [view.random(), view.integers(27), view.integers(1), view.random()]
    assert gen.bit_generator.state == saved     # the Generator itself did not move
    assert draws == [gen.random(), gen.integers(27), gen.integers(1), gen.random()]
    with pytest.raises(ValueError, match="2\\*\\*32"):
        view.integers(0)
    with pytest.raises(ValueError, match="2\\*\\*32"):
        view.integers(2**32 + 1)


def test_other_bit_generators_are_refused():
    with pytest.raises(TypeError, match="PCG64.*MT19937"):
        _rng.state_of(np.random.Generator(np.random.MT19937(0)))
