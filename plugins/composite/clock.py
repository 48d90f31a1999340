"""Clocks of a composite rig: one the devices stamp their samples with before the loop's
clock is chosen, and a simulated rig's virtual clock kept in step with the wall."""

from __future__ import annotations

from dualtip.supervisor.rig import Clock

__all__ = ["PacedClock", "SharedClock"]


class PacedClock:
    """Implements ``dualtip.supervisor.rig.Clock``: a virtual clock (a simulated rig's,
    which steps its world while it waits) that also waits for the wall clock ``wall``, so a
    real device in the loop sees real time. ``now`` is the wall's (s): the loop counts its
    overruns against it."""

    realtime = True

    def __init__(self, inner: Clock, wall: Clock):
        self._inner, self._wall = inner, wall

    def now(self) -> float:
        return self._wall.now()

    def wait_until(self, t: float) -> None:
        self._inner.wait_until(t)
        self._wall.wait_until(t)


class SharedClock:
    """Implements ``dualtip.supervisor.rig.Clock`` by forwarding to ``clock``, set once the
    composite has chosen it; handed to the devices as they are opened so their samples carry
    the loop's time."""

    __slots__ = ("clock",)

    def __init__(self):
        self.clock: Clock | None = None

    @property
    def realtime(self) -> bool:
        return self.clock.realtime

    def now(self) -> float:
        return self.clock.now()

    def wait_until(self, t: float) -> None:
        self.clock.wait_until(t)
