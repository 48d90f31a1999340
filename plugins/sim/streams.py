"""The simulator's random streams: one per component, each reproducible from the run's seed.

Adding a stream never changes what another draws. In use: the world's physics noise
(``default_rng(seed)``, drawn through `BlockNormals`), and ``seeded(seed, k)`` for ``k`` in
the constants below.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ADHESION", "CALIBRATION", "MAP_ERROR", "MICROSCOPE", "OPERATOR", "BlockNormals",
           "seeded"]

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


class BlockNormals:
    """Standard normal draws from ``rng`` taken ``BLOCK`` at a time, handed out in order.

    The values are exactly those of drawing them one call at a time: a ``Generator``'s
    normals come one by one off its bit stream (no value is cached between calls), and
    ``normal(0, σ, n)`` is ``σ·z`` for the same standard normals ``z``. So a stream whose
    every consumer draws normals through this object gives bit-identical results at a
    fraction of the cost of many small ``rng.normal`` calls per tick. Nothing may draw
    from ``rng`` directly once the first block is taken (it would draw past the block);
    the first block is taken on the first draw.

    The blocks are drawn between ticks (`top_up`, after the world's step, when fewer than
    ``AHEAD`` are left), so the rig's read on the tick (10 a tick) finds its normals drawn:
    a block of 4 096 drawn on the tick that ran out cost 90–250 µs, a 4 kHz tick's whole
    period once every ≈ 300 ticks (issue 17). A block of ``BLOCK`` costs ≈ 2–3 µs.
    """

    __slots__ = ("_block", "_next", "_rng")

    BLOCK = 64
    AHEAD = 32
    """Normals left below which `top_up` draws a block (a tick takes 13: the read's 10,
    the world's step's 3)."""

    def __init__(self, rng: np.random.Generator):
        self._rng = rng
        self._block: list[float] = []
        self._next = 0

    def span(self, n: int) -> tuple[list[float], int]:
        """The next ``n`` (≤ ``BLOCK``) standard normal values as ``block[start:start + n]``
        of the returned ``(block, start)``, without copying them (the hot path indexes
        ``block``). ``block`` is never changed afterwards: a new block is a new list."""
        start = self._next
        end = start + n
        if end > len(self._block):
            self._draw()
            start, end = 0, n
        self._next = end
        return self._block, start

    def top_up(self) -> None:
        """Between ticks: draw the next block if fewer than ``AHEAD`` normals are left
        (none before the first draw: the first block is taken by it)."""
        if self._block and len(self._block) - self._next < self.AHEAD:
            self._draw()

    def _draw(self) -> None:
        """The normals not yet handed out, then a new block of ``BLOCK``, as a new list."""
        self._block = self._block[self._next:] + self._rng.standard_normal(self.BLOCK).tolist()
        self._next = 0
