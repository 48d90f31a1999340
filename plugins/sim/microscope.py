"""The optical microscope: a coarse view of the sample, registered to the substrate.

A person at 100× sees positions to about half a micrometre. Every look is a fresh frame with
its own error (σ per axis, normal): two looks at a still sphere differ, so differencing looks
does not reveal nanometre motion. Looking longer averages ``frames`` frames, σ/√frames.
"""

from __future__ import annotations

import math

import numpy as np
from dualtip.plugins.sim.streams import BlockNormals

__all__ = ["Microscope"]


class Microscope:
    """Coarse looks (sample frame, m) at spheres and tips; never the exact truth.

    The world it images is private (``_world``): the operator holding the microscope gets
    looks, not the truth. ``rng`` is the microscope's own stream: its normals are drawn a
    block at a time (`BlockNormals`, the first at set-up), the same values as one
    ``rng.normal(0, σ/√frames, 3)`` a look, without a NumPy call on the look's tick;
    `top_up` draws the next block while the operator has nothing else to do.
    """

    __slots__ = ("_noise", "_sigma", "_world")

    def __init__(self, world, sigma: float, rng: np.random.Generator):
        self._world = world
        self._sigma = sigma
        self._noise = BlockNormals(rng, eager=True)

    def top_up(self) -> None:
        """Draw the next frames' noise ahead if little is left (`BlockNormals.top_up`)."""
        self._noise.top_up()

    def _look(self, position, frames: int) -> tuple[float, float, float]:
        if frames < 1:
            raise ValueError(f"a look takes at least one frame, got {frames}")
        scale = self._sigma / math.sqrt(frames)
        z, i = self._noise.span(3)
        return (position[0] + scale * z[i], position[1] + scale * z[i + 1],
                position[2] + scale * z[i + 2])

    def sphere(self, sphere_id: str, frames: int = 1) -> tuple[float, float, float]:
        """A look at a sphere's centre, sample frame, m (``frames`` frames averaged)."""
        return self._look(self._world.sphere(sphere_id).centre, frames)

    def tip(self, name: str, frames: int = 1) -> tuple[float, float, float]:
        """A look at the apex of Tip I or II, sample frame, m (``frames`` frames averaged)."""
        return self._look(self._world.tip_in_sample(name), frames)
