"""The optical microscope: a coarse view of the sample, registered to the substrate.

A person at 100× sees positions to about half a micrometre. Each object's estimate carries
a bias drawn once per run (σ per axis) that follows the object as it moves: looking longer
does not beat the optical resolution.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Microscope"]


class Microscope:
    """Coarse estimates (sample frame, m) of spheres and tips; never the exact truth."""

    def __init__(self, world, sigma: float, rng: np.random.Generator):
        self._world = world
        self._sigma = sigma
        self._rng = rng
        self._bias: dict[str, np.ndarray] = {}

    def _biased(self, key: str, position) -> tuple[float, float, float]:
        if key not in self._bias:
            self._bias[key] = self._rng.normal(0.0, self._sigma, 3)
        b = self._bias[key]
        return position[0] + b[0], position[1] + b[1], position[2] + b[2]

    def sphere(self, sphere_id: str) -> tuple[float, float, float]:
        """Estimated centre of a sphere, sample frame, m."""
        return self._biased(sphere_id, self._world.sphere(sphere_id).centre)

    def tip(self, name: str) -> tuple[float, float, float]:
        """Estimated apex of Tip I or II, sample frame, m."""
        return self._biased(f"tip {name}", self._world.tip_in_sample(name))
