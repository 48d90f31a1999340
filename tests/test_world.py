"""The simulated rig's tapping physics (SPEC §4): amplitude against tip position."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

R = 2.5e-6
H0 = 0.55e-6


def place_tip_I(world, x, y, z):
    """Put Tip I's apex at a sample-frame position (the nanostage stays at its origin)."""
    world.motorized.position = [x, y, z]
    world.motorized.setpoint = [x, y, z]
    world.step(1e-3)


def amplitude_at(world, x, y):
    place_tip_I(world, x, y, H0)
    return world.amplitude["I"]


def test_amplitude_is_free_far_from_everything(rig_config, quiet_sim, make_world):
    world = make_world(rig_config, quiet_sim)
    assert amplitude_at(world, -10e-6, 0.0) == pytest.approx(quiet_sim.tapping.free_amplitude)


def test_amplitude_falls_as_tip_i_approaches_along_x(rig_config, quiet_sim, make_world):
    world = make_world(rig_config, quiet_sim)
    section = (R**2 - (R - H0) ** 2) ** 0.5
    xs = [-section - gap for gap in (0.9e-6, 0.35e-6, 0.25e-6, 0.15e-6, 0.05e-6)]
    amplitudes = [amplitude_at(world, x, 0.0) for x in xs]
    assert amplitudes[0] == pytest.approx(quiet_sim.tapping.free_amplitude)
    assert all(a > b for a, b in itertools.pairwise(amplitudes[1:]))
    assert amplitudes[-1] < 0.35 * quiet_sim.tapping.free_amplitude


def test_amplitude_reaches_the_touch_amplitude_at_touch(rig_config, quiet_sim, make_world):
    world = make_world(rig_config, quiet_sim)
    section = (R**2 - (R - H0) ** 2) ** 0.5
    touching = amplitude_at(world, -section + 1e-12, 0.0)
    assert touching == pytest.approx(quiet_sim.tapping.touch_amplitude, abs=0.5e-9)
    assert touching == pytest.approx(rig_config.couplings.A_CP, abs=2e-9)


@pytest.mark.parametrize("centre_y", [0.0, 0.8e-6, -1.3e-6], ids=["on-axis", "plus", "minus"])
def test_amplitude_along_y_is_least_on_the_grasp_line(rig_config, quiet_sim, centre_y, make_world):
    world = make_world(rig_config, quiet_sim, spheres=(("s1", (0.0, centre_y), R),))
    x = -(R**2 - (R - H0) ** 2) ** 0.5 - 0.2e-6
    ys = [centre_y + dy * 1e-6 for dy in (-0.6, -0.3, -0.1, 0.0, 0.1, 0.3, 0.6)]
    amplitudes = [amplitude_at(world, x, y) for y in ys]
    assert min(range(len(ys)), key=amplitudes.__getitem__) == ys.index(centre_y)


def test_moving_the_nanostage_moves_the_sphere_under_the_tip(rig_config, quiet_sim, make_world):
    world = make_world(rig_config, quiet_sim)
    x = -(R**2 - (R - H0) ** 2) ** 0.5 - 0.2e-6
    before = amplitude_at(world, x, 0.0)
    world.nanostage.command(-0.1e-6, 0.0, 0.0)
    for _ in range(50):
        world.step(1e-3)
    gap = ((x + 0.1e-6) ** 2 + (H0 - R) ** 2) ** 0.5 - R
    assert world.amplitude["I"] < before
    assert world.amplitude["I"] == pytest.approx(world.curve(gap), abs=1e-12)


def test_a_light_press_leaves_the_sphere_but_for_one_nudge(rig_config, quiet_sim, make_world):
    world = make_world(rig_config, quiet_sim)
    section = (R**2 - (R - H0) ** 2) ** 0.5
    place_tip_I(world, -section + 20e-9, 0.0, H0)  # pressed ≈ 12 nm, below press_depth
    for _ in range(100):
        world.step(1e-3)
    assert world.sphere("s1").centre[0] == pytest.approx(quiet_sim.tapping.tap_nudge)
    assert world.amplitude["I"] < rig_config.couplings.A_CP


def test_pressing_too_hard_pushes_the_sphere(rig_config, quiet_sim, make_world):
    world = make_world(rig_config, quiet_sim)
    section = (R**2 - (R - H0) ** 2) ** 0.5
    place_tip_I(world, -section + 150e-9, 0.0, H0)
    assert world.sphere("s1").centre[0] > 50e-9
    gap, _ = world.nearest_surface("I")
    assert gap == pytest.approx(-quiet_sim.tapping.press_depth, abs=2e-9)


def test_piezotube_has_no_readback_and_lags_its_command(rig_config, sim_config, make_world):
    world = make_world(rig_config, sim_config)
    world.piezotube.command(1e-6, 0.0, 0.0)
    world.step(1e-3)
    lag = 1e-6 - world.piezotube.position[0]
    half = sim_config.piezotube.hysteresis * sim_config.piezotube.hysteresis_span / 2
    assert lag == pytest.approx(half, rel=0.05)


def _every_distance(world, name):
    """``nearest_surface`` as it was: every sphere's distance computed."""
    x, y, z = world.tip_in_sample(name)
    gap, nearest = z, None
    for sphere in world.spheres:
        c = sphere.centre
        g = math.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - sphere.radius
        if g < gap:
            gap, nearest = g, sphere
    return gap, nearest


def test_the_nearest_surfaces_are_those_of_every_distance_bit_for_bit(rig_config, quiet_sim,
                                                                       make_world):
    rng = np.random.default_rng(17)
    layout = [(f"s{k}", tuple(rng.uniform(-8e-6, 8e-6, 2).tolist()),
               float(rng.uniform(2e-6, 3e-6))) for k in range(4)]
    world = make_world(rig_config, quiet_sim, layout)
    found = set()
    for _ in range(3000):
        for stage in (world.motorized, world.manual):
            stage.position = (rng.uniform(-12e-6, 12e-6, 3) * (1, 1, 0.5) + (0, 0, 6e-6)).tolist()
        expected = (_every_distance(world, "I"), _every_distance(world, "II"))
        assert world.nearest_surfaces() == expected
        assert (world.nearest_surface("I"), world.nearest_surface("II")) == expected
        found.update(s.id if s else None for _, s in expected)
    assert found == {None, "s0", "s1", "s2", "s3"}, "every sphere nearest somewhere"


def test_block_normals_hand_out_one_calls_draws_across_small_blocks():
    """The physics noise drawn a small block at a time, ahead between ticks (so that no
    tick draws 4 096 of them), is, value for value, what one call draws; a read after a
    top-up draws nothing."""
    import numpy as np
    from dualtip.plugins.sim.streams import BlockNormals

    normals = BlockNormals(np.random.default_rng(7))
    taken = []
    for n in [10, 3] * (6 * BlockNormals.BLOCK // 13 + 1):
        block, start = normals.span(n)
        taken.extend(block[start:start + n])
        if n == 3:
            normals.top_up()
            assert len(normals._block) - normals._next >= BlockNormals.AHEAD
            drawn = normals._block
            block, start = normals.span(10)
            assert block is drawn, "the read found its normals drawn"
            taken.extend(block[start:start + 10])
    assert len(taken) > 6 * BlockNormals.BLOCK
    assert taken == np.random.default_rng(7).standard_normal(len(taken)).tolist()
