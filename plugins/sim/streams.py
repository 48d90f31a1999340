"""The simulator's random streams: one per component, each reproducible from the run's seed.

Adding a stream never changes what another draws. In use: the world's physics noise
(``default_rng(seed)``, drawn through `BlockNormals`), and ``seeded(seed, k)`` for ``k`` in
the constants below.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ADHESION", "CALIBRATION", "MAP_ERROR", "MICROSCOPE", "OPERATOR", "BlockDoubles",
           "BlockNormals", "pcg64_jump", "seeded"]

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

    def __init__(self, rng: np.random.Generator, *, eager: bool = False):
        self._rng = rng
        self._block: list[float] = []
        self._next = 0
        if eager:  # a stream nothing else draws from: the first block now, at set-up
            self._draw()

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
        (none before the first draw unless ``eager``: the first block is taken by it)."""
        if self._block and len(self._block) - self._next < self.AHEAD:
            self._draw()

    def _draw(self) -> None:
        """The normals not yet handed out, then a new block of ``BLOCK``, as a new list."""
        self._block = self._block[self._next:] + self._rng.standard_normal(self.BLOCK).tolist()
        self._next = 0


PCG64_MULTIPLIER = 0x2360ED051FC65DA44385DF649FCCF645
"""The 128-bit LCG multiplier of NumPy's ``PCG64``: each output steps its state
``state·M + inc`` (mod 2¹²⁸)."""
MASK_128 = (1 << 128) - 1


def pcg64_jump(state: int, inc: int, steps: int) -> int:
    """The 128-bit LCG state of ``PCG64`` ``steps`` outputs after ``state`` (its increment
    ``inc``): ``steps`` applications of ``s·M + inc`` composed by squaring, as ``advance``
    does (≈ 2 log₂ steps big-integer products)."""
    mult, plus, acc_mult, acc_plus = PCG64_MULTIPLIER, inc, 1, 0
    while steps:
        if steps & 1:
            acc_mult = acc_mult * mult & MASK_128
            acc_plus = (acc_plus * mult + plus) & MASK_128
        plus = (mult + 1) * plus & MASK_128
        mult = mult * mult & MASK_128
        steps >>= 1
    return (acc_mult * state + acc_plus) & MASK_128


LOOK_AHEAD = 4
"""Stream positions past the next one whose normal `BlockDoubles.top_up` draws ahead."""


class BlockDoubles:
    """``random``, ``uniform`` and ``normal`` draws off ``rng`` (a ``PCG64`` ``Generator``),
    the same values as its own methods give called one at a time, drawn ahead while the
    caller has nothing else to do (the simulated operator's habits: a NumPy call on a stream
    drawn a few times a phase costs 5–20 µs cold, and a behaviour's start takes several, on
    one 250 µs tick at 4 kHz).

    Each of ``rng``'s outputs (64 bits) gives one double: ``random()`` is that output scaled
    to [0, 1) and ``uniform(low, high)`` is ``low + (high − low)·random()``, in that order of
    operations, so a block of ``random(BLOCK)`` hands out exactly the one-by-one values. A
    normal, ``loc + scale·z``, takes a varying number of outputs for its ``z``: `top_up`
    draws the ``z`` that would start at each of the next few positions of the stream, and
    how many outputs it takes, on a spare generator set to that position; ``normal`` uses
    it (or draws it there at once if not ready) and skips the doubles of those outputs.
    Nothing may draw from ``rng`` directly once this object exists.
    """

    __slots__ = ("_base", "_block", "_inc", "_next", "_normals", "_origin", "_rng", "_spare",
                 "_spare_at", "_spare_rng")

    BLOCK = 256
    AHEAD = 128
    """Doubles left below which `top_up` draws a block (an alignment stroke takes ≈ 10)."""

    def __init__(self, rng: np.random.Generator):
        bits = rng.bit_generator
        if not isinstance(bits, np.random.PCG64):
            raise TypeError(f"BlockDoubles needs a PCG64 stream, got {type(bits).__name__}")
        self._rng = rng
        self._origin = bits.state
        self._inc = self._origin["state"]["inc"]
        self._spare = np.random.PCG64(0)
        self._spare_rng = np.random.Generator(self._spare)
        self._spare_at = (-1, 0)
        """The spare generator's stream position and LCG state (−1: not yet set)."""
        self._base = 0
        """Outputs of ``rng`` (since this object was made) before ``_block[0]``."""
        self._block: list[float] = []
        self._next = 0
        self._normals: dict[int, tuple[float, int]] = {}
        """Stream position: (the standard normal starting there, outputs it takes)."""
        self._draw()

    def random(self) -> float:
        """``rng.random()``: uniform on [0, 1)."""
        i = self._next
        if i >= len(self._block):
            self._draw()
            i = 0
        self._next = i + 1
        return self._block[i]

    def uniform(self, low: float, high: float) -> float:
        """``rng.uniform(low, high)``."""
        return low + (high - low) * self.random()

    def normal(self, loc: float, scale: float) -> float:
        """``rng.normal(loc, scale)``."""
        position = self._base + self._next
        z, outputs = self._normals.pop(position, None) or self._standard_normal(position)
        while len(self._block) - self._next < outputs:
            self._draw()
        self._next += outputs
        return loc + scale * z

    def top_up(self) -> bool:
        """Draw the next block if fewer than ``AHEAD`` doubles are left, else one of the next
        positions' normals not yet drawn; at most one NumPy draw a call (setting the spare
        generator to a position is one call's work, drawing its normal the next's). False
        when there was nothing left to draw."""
        if len(self._block) - self._next < self.AHEAD:
            self._draw()
            return True
        position, normals = self._base + self._next, self._normals
        for ahead in range(position, position + LOOK_AHEAD + 1):
            if ahead not in normals:
                for stale in [p for p in normals if p < position]:
                    del normals[stale]
                if self._spare_at[0] != ahead:
                    self._set_spare(ahead)
                else:
                    normals[ahead] = self._standard_normal(ahead)
                return True
        return False

    def _standard_normal(self, position: int) -> tuple[float, int]:
        """The standard normal ``rng`` would draw from ``position`` and the outputs it takes
        (counted by stepping the LCG's state to the spare generator's after the draw). The
        spare generator is set to ``position`` unless it is there already (it stays where
        the last normal left it, so the next position's is mostly one NumPy draw)."""
        if self._spare_at[0] != position:
            self._set_spare(position)
        state = self._spare_at[1]
        z = self._spare_rng.standard_normal()
        after = self._spare.state["state"]["state"]
        inc, outputs = self._inc, 0
        while state != after:
            state = (state * PCG64_MULTIPLIER + inc) & MASK_128
            outputs += 1
        self._spare_at = (position + outputs, after)
        return z, outputs

    def _set_spare(self, position: int) -> None:
        """Set the spare generator to ``rng``'s state at stream ``position`` (one NumPy call:
        the LCG's state there is `pcg64_jump`'s)."""
        state = pcg64_jump(self._origin["state"]["state"], self._inc, position)
        self._spare.state = {"bit_generator": "PCG64", "state": {"state": state, "inc": self._inc},
                             "has_uint32": 0, "uinteger": 0}
        self._spare_at = (position, state)

    def _draw(self) -> None:
        """The doubles not yet handed out, then a new block of ``BLOCK``, as a new list."""
        self._base += self._next
        self._block = self._block[self._next:] + self._rng.random(self.BLOCK).tolist()
        self._next = 0
