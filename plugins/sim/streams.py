"""The simulator's random streams: one per component, each reproducible from the run's seed.

Adding a stream never changes what another draws. In use: the world's physics noise
(``default_rng(seed)``), and ``seeded(seed, k)`` for ``k`` in the constants below.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ADHESION", "CALIBRATION", "MAP_ERROR", "MICROSCOPE", "OPERATOR", "seeded"]

ADHESION = 1
"""Each sphere's work of adhesion (the ±spread of W)."""
MICROSCOPE = 2
"""The microscope's noise, fresh on every look."""
OPERATOR = 3
"""The simulated operator's habits (speeds, forces, strokes)."""
MAP_ERROR = 4
"""The true centres and radii about the protocol's map."""
CALIBRATION = 5
"""The true constants about rig.yaml's calibrated ones."""


def seeded(seed: int, stream: int) -> np.random.Generator:
    """An independent random stream per component, reproducible from one seed."""
    return np.random.default_rng([seed, stream])
