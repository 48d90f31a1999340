"""Wall-clock pacing: how the loop waits for its next deadline, adapted to the period and to
the scheduling the loop's thread was granted.

A sleep returns late: under ``SCHED_OTHER`` by ≈ 70–120 µs on this machine class (the
timer slack of 50 µs plus the wake-up), under ``SCHED_FIFO`` by ≈ 25 µs, but on a loaded
VM by more than 80 µs in about 1 % of the sleeps (the hypervisor's wake-up). So the clock
sleeps to ``spin`` before the deadline, then spins. ``Pacing.choose`` picks ``spin``:

- ``SCHED_OTHER``: ``OTHER_SPIN`` (0.3 ms). At a period shorter than that (above 3.3 kHz) the
  loop never sleeps: it spins through every period, which keeps an ordinary process on its
  core better than a sleep would (a sleeping one is woken late, a busy one only preempted).
- ``SCHED_FIFO``: ``FIFO_SPIN`` (0.2 ms), and at most the period less its ``rest``: a
  ``SCHED_FIFO`` thread that never sleeps is stopped for the rest of each second once it has
  used ``sched_rt_runtime_us`` (by default 950 ms) of it, a 50 ms stall — hundreds of
  overruns a second at 4 kHz. So each period it sleeps at least ``rest`` (``FIFO_REST`` of
  the period, twice the 5 % the kernel keeps back), even when that leaves less than
  ``spin`` before the deadline, as long as it leaves ``FIFO_LATE`` (a late wake-up would make
  the next tick late). The rest a period skips is owed; once ``FIFO_OWED`` is owed (a
  sustained phase of long ticks) the rest is taken wherever it fits, until the debt is
  paid: the loop may then start a tick late rather than be throttled.
  On the loaded VM of benchmarks/README, a margin of 80 µs left the 4 kHz null rig's period
  p99 at 63–86 µs, one of 200 µs at 2–37 µs.

``WallClock`` counts what it did (``waits``, ``sleeps``, ``spin_s``), so a run can report
how it paced (``describe``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["FIFO_LATE", "FIFO_OWED", "FIFO_REST", "FIFO_SPIN", "OTHER_SPIN", "RESET_ON_FORK",
           "Pacing", "WallClock", "describe_report", "thread_is_fifo"]

OTHER_SPIN = 0.3e-3
"""s spun before each deadline under ``SCHED_OTHER`` (a sleep's overshoot there ≈ 0.1–0.2 ms)."""
FIFO_SPIN = 200e-6
"""s spun before each deadline under ``SCHED_FIFO`` (beyond the lateness of its wake-ups on a
loaded VM: module docstring)."""
FIFO_REST = 0.1
"""Least fraction of each period a ``SCHED_FIFO`` loop sleeps (the kernel's RT throttling
keeps back 5 % of each second)."""
FIFO_LATE = 50e-6
"""s a period's rest must leave before the deadline (a FIFO wake-up is ≈ 25 µs late)."""
FIFO_OWED = 5e-3
"""s of rest owed after which the rest is taken wherever it fits (module docstring)."""


@dataclass(frozen=True, slots=True)
class Pacing:
    """How a ``WallClock`` waits: sleep until ``spin`` s before the deadline, but at least
    ``rest`` s where that much is left, then spin; ``policy`` is the scheduling it was
    chosen for and ``period`` the loop's (s)."""

    spin: float
    policy: str
    period: float | None = None
    rest: float = 0.0

    @classmethod
    def choose(cls, period: float | None, fifo: bool) -> Pacing:
        """The pacing for a loop of ``period`` s (None: unknown) on a thread that is
        (``fifo``) or is not ``SCHED_FIFO`` (module docstring)."""
        if not fifo:
            return cls(OTHER_SPIN, "SCHED_OTHER", period)
        if period is None:
            return cls(FIFO_SPIN, "SCHED_FIFO")
        rest = FIFO_REST * period
        return cls(min(FIFO_SPIN, period - rest), "SCHED_FIFO", period, rest)

    @property
    def sleeps(self) -> bool:
        """Whether a period leaves room to sleep (a tick of no cost sleeps every period)."""
        return self.period is None or self.rest > 0.0 or self.period > self.spin

    def nap(self, remaining: float, owed: float = 0.0) -> float:
        """s to sleep with ``remaining`` s left before the deadline and ``owed`` s of rest
        owed (0: spin only)."""
        nap = remaining - self.spin
        if nap >= self.rest:
            return nap
        rest = self.rest
        if rest > 0.0 and remaining > rest + (0.0 if owed >= FIFO_OWED else FIFO_LATE):
            return rest
        return 0.0

    def describe(self) -> str:
        if not self.sleeps:
            return (f"{self.policy}: spins through each {self.period * 1e6:g} µs period "
                    f"(spin margin {self.spin * 1e6:g} µs)")
        rest = f", at least {self.rest * 1e6:g} µs a period" if self.rest > 0.0 else ""
        return (f"{self.policy}: sleeps to {self.spin * 1e6:g} µs before each deadline{rest}, "
                "then spins")

    def as_dict(self) -> dict:
        return {"policy": self.policy, "spin_us": round(self.spin * 1e6, 3),
                "rest_us": round(self.rest * 1e6, 3),
                "period_us": None if self.period is None else round(self.period * 1e6, 3),
                "sleeps_each_period": self.sleeps, "describe": self.describe()}


RESET_ON_FORK = getattr(os, "SCHED_RESET_ON_FORK", 0)
"""Asked with ``SCHED_FIFO`` (`dualtip.supervisor.tick.realtime`), masked off a policy read
back (0 where the platform has none): a process the loop's starts (the fits' helper, the
view's) begins ``SCHED_OTHER`` — one inheriting ``SCHED_FIFO`` at the loop's priority on the
loop's core would hold it until it blocked (the helper's imports: a 0.6 s stall)."""


def describe_report(report: dict) -> str:
    """One line of a `WallClock.report`: its pacing and what the clock did with it."""
    return (f"{report['describe']}; slept in {report['sleeps']} of {report['waits']} periods, "
            f"spun {report['spin_s']:.3f} s")


def thread_is_fifo() -> bool:
    """Whether the calling thread is scheduled ``SCHED_FIFO`` (False where unknowable)."""
    try:
        policy = os.sched_getscheduler(0) & ~RESET_ON_FORK
        return policy == os.SCHED_FIFO
    except (AttributeError, OSError):
        return False


class WallClock:
    """Implements ``dualtip.supervisor.rig.Clock`` on ``time_source`` (default
    ``time.perf_counter``), waiting as ``pacing`` says (module docstring).

    ``Loop.run`` calls ``pace(period)`` before its first tick, on the loop's thread: the
    pacing is then chosen for that period and that thread's scheduling. ``sleep`` and
    ``time_source`` are injectable (tests pass a fake time).
    """

    realtime = True

    def __init__(self, pacing: Pacing | None = None, *,
                 time_source: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep):
        self._time, self._sleep = time_source, sleep
        self._start = time_source()
        self.pacing = pacing or Pacing.choose(None, fifo=False)
        self.waits = 0
        """``wait_until`` calls."""
        self.sleeps = 0
        """Of those, the ones that slept."""
        self.spin_s = 0.0
        """s spent spinning in all."""
        self.owed = 0.0
        """s of rest owed (``Pacing.rest`` a period, less the time slept)."""

    def pace(self, period: float, fifo: bool | None = None) -> Pacing:
        """Choose the pacing for ``period`` s on the calling thread (``fifo``: its
        scheduling, read from the operating system if None); return it."""
        self.pacing = Pacing.choose(period, thread_is_fifo() if fifo is None else fifo)
        return self.pacing

    def now(self) -> float:
        return self._time() - self._start

    def wait_until(self, t: float) -> None:
        clock, target = self._time, t + self._start
        self.waits += 1
        pacing = self.pacing
        before = clock()
        nap = pacing.nap(target - before, self.owed)
        if nap > 0.0:
            self._sleep(nap)
            self.sleeps += 1
        began = clock()
        if pacing.rest > 0.0:
            self.owed = max(0.0, self.owed + pacing.rest - (began - before))
        now = began
        while now < target:
            now = clock()
        self.spin_s += now - began

    def report(self) -> dict:
        """The pacing and what the clock did with it."""
        return self.pacing.as_dict() | {"waits": self.waits, "sleeps": self.sleeps,
                                        "spin_s": round(self.spin_s, 6)}
