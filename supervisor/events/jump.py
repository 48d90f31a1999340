"""Online detection of the pull-off: a sudden rise of the summed tip force (Table III B–C).

While the sphere is pulled against adhesion the summed force ``F_ao`` falls smoothly; at
pull-off the sphere leaves the substrate and ``F_ao`` jumps up within one sample by the
pull less what the slid grip takes back (SPEC §4 (ii)): about half of 2πRW on the
published 2.5 µm sphere, as little as ≈ 10 % (80 nN) on a 3 µm one of low adhesion, where
the pick-and-place detector also reads the pull-off from the force ceasing to follow the
lift (``dualtip.plugins.detectors.pickplace.pulloff``). ``JumpDetector`` compares each
sample with the one ``window`` samples earlier and fires after ``confirm`` consecutive
rises above ``jump`` (N): noise (≈ 1.4 nN rms on the sum) and the slow fall of the pull
cannot reach it.
"""

from __future__ import annotations

__all__ = ["JumpDetector"]


class JumpDetector:
    """``detector(value) -> bool``: True once ``value`` rose by ``jump`` over ``window`` samples.

    Plain floats and a fixed ring buffer: no allocation per sample.
    """

    __slots__ = ("_count", "_history", "_index", "_seen", "confirm", "jump", "window")

    def __init__(self, jump: float, window: int, confirm: int = 2):
        self.jump, self.window, self.confirm = jump, max(1, window), confirm
        self._history = [0.0] * self.window
        self._index = 0
        self._seen = 0
        self._count = 0

    def __call__(self, value: float) -> bool:
        history, index = self._history, self._index
        earlier = history[index]
        history[index] = value
        self._index = (index + 1) % self.window
        if self._seen < self.window:
            self._seen += 1
            return False
        self._count = self._count + 1 if value - earlier > self.jump else 0
        return self._count >= self.confirm

    def reset(self) -> None:
        self._seen = self._count = self._index = 0
