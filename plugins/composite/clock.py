"""Clocks of a composite rig: one the devices stamp their samples with before the loop's
clock is chosen, and a simulated rig's virtual clock kept in step with the wall."""

from __future__ import annotations

from dualtip.supervisor.rig import Clock

__all__ = ["PacedClock", "SharedClock"]


class PacedClock:
    """Implements ``dualtip.supervisor.rig.Clock``: a virtual clock (a simulated rig's,
    which steps its world while it waits) that also waits for the wall clock ``wall``, so a
    real device in the loop sees real time.

    Time is the virtual clock's (s), its origin tied to the wall's on first use: ``now`` is
    the wall's time since then plus the virtual time it started from, so the loop counts its
    overruns against real time, and the set-up before the loop (however long it took) is not
    taken for lateness.
    """

    realtime = True

    def __init__(self, inner: Clock, wall: Clock):
        self._inner, self._wall = inner, wall
        self._offset: float | None = None

    def _origin(self) -> float:
        if self._offset is None:
            self._offset = self._wall.now() - self._inner.now()
        return self._offset

    def pace(self, period: float) -> None:
        """Let the wall clock pace for ``period`` s (``dualtip.supervisor.tick.pacing``)."""
        pace = getattr(self._wall, "pace", None)
        if pace is not None:
            pace(period)

    def report(self) -> dict | None:
        """The wall clock's pacing and what it did (``WallClock.report``), if it says."""
        report = getattr(self._wall, "report", None)
        return None if report is None else report()

    def now(self) -> float:
        return self._wall.now() - self._origin()

    def wait_until(self, t: float) -> None:
        offset = self._origin()
        self._inner.wait_until(t)
        self._wall.wait_until(t + offset)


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
