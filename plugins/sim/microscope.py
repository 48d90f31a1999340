"""The optical microscope: a coarse view of the sample, registered to the substrate.

A person at 100× sees positions to about half a micrometre. Every look is a fresh frame with
its own error (σ per axis, normal): two looks at a still sphere differ, so differencing looks
does not reveal nanometre motion. Looking longer averages ``frames`` frames, σ/√frames.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Microscope"]


class Microscope:
    """Coarse looks (sample frame, m) at spheres and tips; never the exact truth.

    The world it images is private (``_world``): the operator holding the microscope gets
    looks, not the truth.
    """

    __slots__ = ("_rng", "_sigma", "_world")

    def __init__(self, world, sigma: float, rng: np.random.Generator):
        self._world = world
        self._sigma = sigma
        self._rng = rng

    def _look(self, position, frames: int) -> tuple[float, float, float]:
        if frames < 1:
            raise ValueError(f"a look takes at least one frame, got {frames}")
        e = self._rng.normal(0.0, self._sigma / math.sqrt(frames), 3)
        return (float(position[0] + e[0]), float(position[1] + e[1]),
                float(position[2] + e[2]))

    def sphere(self, sphere_id: str, frames: int = 1) -> tuple[float, float, float]:
        """A look at a sphere's centre, sample frame, m (``frames`` frames averaged)."""
        return self._look(self._world.sphere(sphere_id).centre, frames)

    def tip(self, name: str, frames: int = 1) -> tuple[float, float, float]:
        """A look at the apex of Tip I or II, sample frame, m (``frames`` frames averaged)."""
        return self._look(self._world.tip_in_sample(name), frames)
