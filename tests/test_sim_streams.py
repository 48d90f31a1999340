"""The simulated operator's random draws taken ahead (``BlockDoubles``): the very values of
the ``Generator``'s own one-by-one calls, in any mix of kinds and top-ups."""

from __future__ import annotations

import numpy as np
import pytest
from dualtip.plugins.sim.streams import BlockDoubles, pcg64_jump


def draw(source, kind: int) -> float:
    if kind == 0:
        return source.random()
    if kind == 1:
        return source.uniform(0.4e-6, 0.8e-6)
    return source.normal(0.3, 0.1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_a_mix_of_draws_and_top_ups_gives_the_generators_values(seed):
    """Doubles, uniforms and normals (each normal taking one or, rarely, several of the
    stream's outputs) in a random order, with any number of top-ups between them."""
    reference = np.random.default_rng([seed, 3])
    draws = BlockDoubles(np.random.default_rng([seed, 3]))
    order = np.random.default_rng(seed + 100)
    taken = 0
    for _ in range(3 * BlockDoubles.BLOCK):
        kind = int(order.integers(0, 3))
        assert draw(draws, kind) == draw(reference, kind)
        taken += 1
        for _ in range(int(order.integers(0, 4))):
            draws.top_up()
    assert taken == 3 * BlockDoubles.BLOCK


def test_a_normal_drawn_ahead_is_ready_and_skips_its_outputs():
    """After enough top-ups the normal at the next position is drawn ahead (``normal``
    draws nothing more), and the doubles after it are those that follow in the stream."""
    reference = np.random.default_rng([9, 3])
    draws = BlockDoubles(np.random.default_rng([9, 3]))
    for _ in range(12):
        draws.top_up()
    assert draws.top_up() is False, "nothing left to draw ahead"
    position = draws._base + draws._next
    assert position + 1 in draws._normals
    assert draws.random() == reference.random()
    assert draws.normal(0.0, 0.1e-6) == reference.normal(0.0, 0.1e-6)
    assert position + 1 not in draws._normals
    assert [draws.uniform(-0.3, 0.3) for _ in range(6)] == \
        [reference.uniform(-0.3, 0.3) for _ in range(6)]


def test_a_stream_other_than_pcg64_is_refused():
    with pytest.raises(TypeError, match="PCG64"):
        BlockDoubles(np.random.Generator(np.random.MT19937(1)))


def test_a_normal_taking_several_outputs_skips_them_all():
    """The ziggurat's rare rejections take more than one output: the doubles after such a
    normal come after all of them."""
    probe = BlockDoubles(np.random.default_rng([2, 3]))
    position = next(p for p in range(5000) if probe._standard_normal(p)[1] > 1)
    reference = np.random.default_rng([2, 3])
    draws = BlockDoubles(np.random.default_rng([2, 3]))
    assert [draws.random() for _ in range(position)] == \
        [reference.random() for _ in range(position)]
    assert draws.normal(0.0, 1.0) == reference.normal(0.0, 1.0)
    assert draws._base + draws._next > position + 1
    assert [draws.random() for _ in range(5)] == [reference.random() for _ in range(5)]


@pytest.mark.parametrize("steps", [0, 1, 2, 7, 1000, 123_457])
def test_the_lcg_jump_is_numpys_advance(steps):
    state = np.random.default_rng([4, 3]).bit_generator.state
    advanced = np.random.PCG64(0)
    advanced.state = state
    advanced.advance(steps)
    lcg = state["state"]
    assert pcg64_jump(lcg["state"], lcg["inc"], steps) == advanced.state["state"]["state"]
