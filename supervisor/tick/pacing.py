"""Wall-clock pacing: how the loop waits for its next deadline, adapted to the period and to
the scheduling the loop's thread was granted.

A sleep returns late: under ``SCHED_OTHER`` by ≈ 70–120 µs on this machine class (the
timer slack of 50 µs plus the wake-up), under ``SCHED_FIFO`` by ≈ 25 µs (p99 ≈ 70 µs; a
real-time thread has no timer slack and preempts every ordinary one). So the clock sleeps to
``spin`` before the deadline, then spins. ``Pacing.choose`` picks ``spin``:

- ``SCHED_OTHER``: ``OTHER_SPIN`` (0.3 ms). At a period shorter than that (above 3.3 kHz) the
  loop never sleeps: it spins through every period, which keeps an ordinary process on its
  core better than a sleep would (a sleeping one is woken late, a busy one only preempted).
- ``SCHED_FIFO``: ``FIFO_SPIN`` (80 µs, the p99 wake-up), at most ``FIFO_SHARE`` of the
  period, so that each period the thread sleeps and leaves the core to the kernel: a
  ``SCHED_FIFO`` thread that never sleeps is stopped for the rest of each second once it has
  used ``sched_rt_runtime_us`` (by default 950 ms) of it, a 50 ms stall — hundreds of
  overruns a second at 4 kHz.

``WallClock`` counts what it did (``waits``, ``sleeps``, ``spin_s``), so a run can report
how it paced (``describe``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["FIFO_SHARE", "FIFO_SPIN", "OTHER_SPIN", "RESET_ON_FORK", "Pacing", "WallClock",
           "describe_report", "thread_is_fifo"]

OTHER_SPIN = 0.3e-3
"""s spun before each deadline under ``SCHED_OTHER`` (a sleep's overshoot there ≈ 0.1–0.2 ms)."""
FIFO_SPIN = 80e-6
"""s spun before each deadline under ``SCHED_FIFO`` (the p99 of its wake-up's lateness)."""
FIFO_SHARE = 0.4
"""Largest fraction of the period spun under ``SCHED_FIFO``."""


@dataclass(frozen=True, slots=True)
class Pacing:
    """How a ``WallClock`` waits: sleep until ``spin`` s before the deadline, then spin;
    ``policy`` is the scheduling it was chosen for and ``period`` the loop's (s)."""

    spin: float
    policy: str
    period: float | None = None

    @classmethod
    def choose(cls, period: float | None, fifo: bool) -> Pacing:
        """The pacing for a loop of ``period`` s (None: unknown) on a thread that is
        (``fifo``) or is not ``SCHED_FIFO`` (module docstring)."""
        if not fifo:
            return cls(OTHER_SPIN, "SCHED_OTHER", period)
        spin = FIFO_SPIN if period is None else min(FIFO_SPIN, FIFO_SHARE * period)
        return cls(spin, "SCHED_FIFO", period)

    @property
    def sleeps(self) -> bool:
        """Whether a period leaves room to sleep (a tick of no cost sleeps every period)."""
        return self.period is None or self.period > self.spin

    def describe(self) -> str:
        if not self.sleeps:
            return (f"{self.policy}: spins through each {self.period * 1e6:g} µs period "
                    f"(spin margin {self.spin * 1e6:g} µs)")
        return f"{self.policy}: sleeps to {self.spin * 1e6:g} µs before each deadline, then spins"

    def as_dict(self) -> dict:
        return {"policy": self.policy, "spin_us": round(self.spin * 1e6, 3),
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
        remaining = target - clock()
        spin = self.pacing.spin
        if remaining > spin:
            self._sleep(remaining - spin)
            self.sleeps += 1
        began = clock()
        now = began
        while now < target:
            now = clock()
        self.spin_s += now - began

    def report(self) -> dict:
        """The pacing and what the clock did with it."""
        return self.pacing.as_dict() | {"waits": self.waits, "sleeps": self.sleeps,
                                        "spin_s": round(self.spin_s, 6)}
