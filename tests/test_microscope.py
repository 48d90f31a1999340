"""The operator's microscope: fresh noise on every look, longer looks average frames."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.sim.setup import make_setup
from dualtip.supervisor.inputs.protocol import Scene, SphereSpec
from dualtip.supervisor.registry import SetupRequest

ROOT = Path(__file__).resolve().parents[1]
LOOKS = 3000


@pytest.fixture(scope="module")
def rig(rig_config):
    """The operator's microscope and the evaluator of a one-sphere sim rig."""
    scene = Scene(spheres=[SphereSpec(id="s1", position=(1e-6, -2e-6), radius=2.5e-6)])
    request = SetupRequest(sim_path=ROOT / "config" / "sim.yaml", scene=scene, seed=4)
    setup, evaluator = make_setup(rig_config, request)
    return setup.console.microscope, evaluator


def looks(microscope, frames: int, what=("sphere", "s1")) -> np.ndarray:
    kind, name = what
    return np.array([getattr(microscope, kind)(name, frames=frames) for _ in range(LOOKS)])


def test_two_looks_at_a_still_sphere_differ(rig):
    microscope, _ = rig
    first, second = microscope.sphere("s1"), microscope.sphere("s1")
    assert first != second
    assert math.dist(first, second) > 1e-9


@pytest.mark.parametrize("what", [("sphere", "s1"), ("tip", "I"), ("tip", "II")],
                         ids=["sphere", "tip-I", "tip-II"])
def test_looks_scatter_about_the_truth_with_sigma(rig, sim_config, what):
    microscope, evaluator = rig
    true = evaluator.sphere("s1")[0] if what[0] == "sphere" else evaluator.tip(what[1])
    seen = looks(microscope, 1, what)
    sigma = sim_config.microscope.sigma
    assert np.std(seen, axis=0) == pytest.approx([sigma] * 3, rel=0.1)
    assert np.abs(seen.mean(axis=0) - true).max() < 4 * sigma / math.sqrt(LOOKS)


@pytest.mark.parametrize("frames", [4, 16], ids=lambda n: f"{n}-frames")
def test_averaging_frames_shrinks_the_spread_as_one_over_root_n(rig, sim_config, frames):
    microscope, _ = rig
    spread = np.std(looks(microscope, frames), axis=0)
    single = np.std(looks(microscope, 1), axis=0)
    assert spread / single == pytest.approx([1 / math.sqrt(frames)] * 3, rel=0.1)


def test_a_look_takes_a_frame_at_least(rig):
    microscope, _ = rig
    with pytest.raises(ValueError, match="at least one frame"):
        microscope.sphere("s1", frames=0)


def test_looks_are_the_one_call_draws_of_the_microscope_stream(rig_config):
    """Drawn a block ahead (no NumPy call on a look's tick), the looks are, value for value,
    what one ``normal(0, σ/√frames, 3)`` a look on the microscope's stream gives: a top-up
    between looks changes none of them."""
    from dualtip.plugins.sim.microscope import Microscope
    from dualtip.plugins.sim.streams import BlockNormals

    class Still:
        """A world whose one sphere stays put."""

        def __init__(self):
            self.centre = [1e-6, -2e-6, 2.5e-6]

        def sphere(self, sphere_id):
            return self

    sigma = 0.5e-6
    world = Still()
    microscope = Microscope(world, sigma, np.random.default_rng([4, 2]))
    reference = np.random.default_rng([4, 2])
    for k in range(2 * BlockNormals.BLOCK):
        frames = (1, 4, 16)[k % 3]
        e = reference.normal(0.0, sigma / math.sqrt(frames), 3)
        expected = tuple(float(c + v) for c, v in zip(world.centre, e, strict=True))
        assert microscope.sphere("s1", frames=frames) == expected
        if k % 5 == 0:
            microscope.top_up()
