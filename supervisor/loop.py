"""The fixed-rate tick loop: read → sense → phase (drive, couplings, detectors) → safety →
write → observers; the machine is triggered only when an event fires.

Time comes from an injected clock: virtual on the simulated rig (as fast as it can), the
wall clock on hardware (sleep to just before the deadline, then spin; overruns counted).
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass

from .context import Command
from .machine import Supervisor
from .rig import Setup
from .safety import Safety
from .signals import Sensing, Signals

__all__ = ["Loop", "LoopStats", "WallClock"]

TickObserver = Callable[[object, Signals, tuple, Command], None]


@dataclass(slots=True)
class LoopStats:
    ticks: int = 0
    overruns: int = 0
    consecutive_overruns: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0


class WallClock:
    """Implements ``supervisor.rig.Clock`` on ``time.perf_counter``.

    ``wait_until`` sleeps until ``spin`` seconds before the deadline, then spins, since a
    sleep overshoots by ≈ 0.1–0.2 ms.
    """

    realtime = True

    def __init__(self, spin: float = 0.0003):
        self._start = time.perf_counter()
        self._spin = spin

    def now(self) -> float:
        return time.perf_counter() - self._start

    def wait_until(self, t: float) -> None:
        remaining = t - self.now()
        if remaining > self._spin:
            time.sleep(remaining - self._spin)
        while self.now() < t:
            pass


class Loop:
    """Runs a supervisor on a setup until a terminal state or ``max_time`` (s)."""

    def __init__(self, setup: Setup, supervisor: Supervisor, *, rate: float,
                 observers: tuple[TickObserver, ...] = (), max_time: float = 600.0,
                 max_overruns: int = 5):
        self.setup, self.supervisor = setup, supervisor
        run = supervisor.run
        self.dt = 1.0 / rate
        run.dt = self.dt
        self.sensing = Sensing(run.config.cantilevers)
        self.signals = supervisor.signals
        self.safety = Safety(run.config)
        self.command = Command()
        self.observers = list(observers)
        self.max_time = max_time
        self.max_overruns = max_overruns
        self.stats = LoopStats()

    def start(self) -> None:
        """Initialise the actuators' set-points from the rig and enter the first phase."""
        rig, run = self.setup.rig, self.supervisor.run
        reading = rig.read()
        run.setpoints["nanostage"][:] = reading.nanostage
        run.setpoints["motorized"][:] = reading.motorized
        self.sensing.update(reading, self.signals)
        self.supervisor.start(reading, self.setup.haptic.position())

    def tick(self) -> None:
        """One period of the loop."""
        setup, sup, sig, cmd = self.setup, self.supervisor, self.signals, self.command
        reading = setup.rig.read()
        valid = self.sensing.update(reading, sig)
        handle = setup.haptic.position()
        event = sup.phase.step(reading, sig, handle, cmd, self.dt)
        run = sup.run
        self.safety.apply(cmd, run.setpoints)
        actuator = cmd.actuator
        if actuator is not None:
            sp = cmd.setpoint
            setup.rig.move(actuator, sp[0], sp[1], sp[2])
            run.setpoints[actuator][:] = sp
        force = cmd.force
        setup.haptic.apply_force(force[0], force[1], force[2])
        for observe in self.observers:
            observe(reading, sig, handle, cmd)
        if not valid:
            sup.fail("measurement not finite (photodiode dropout)")
            return
        command = setup.console.poll()
        if command is not None:
            sup.fire(command, reading, handle)
        if event is not None:
            sup.fire(event, reading, handle)

    def run(self) -> LoopStats:
        """Tick at the configured rate until the machine finishes or time runs out."""
        clock, stats, sup = self.setup.clock, self.stats, self.supervisor
        self.start()
        gc.collect()
        gc.freeze()
        wall0 = time.perf_counter()
        deadline = clock.now()
        try:
            while not sup.finished and deadline < self.max_time:
                self.tick()
                stats.ticks += 1
                deadline += self.dt
                if clock.realtime:
                    self._count_overrun(clock.now() - deadline)
                clock.wait_until(deadline)
        finally:
            gc.unfreeze()
            stats.sim_time_s = clock.now()
            stats.wall_time_s = time.perf_counter() - wall0
            self._hold()
        return stats

    def _count_overrun(self, late: float) -> None:
        stats = self.stats
        if late > 0.0:
            stats.overruns += 1
            stats.consecutive_overruns += 1
            if stats.consecutive_overruns >= self.max_overruns:
                self.supervisor.fail(f"{stats.consecutive_overruns} consecutive overruns")
        else:
            stats.consecutive_overruns = 0

    def _hold(self) -> None:
        """Leave the rig safe: zero haptic force, actuators held."""
        self.setup.haptic.apply_force(0.0, 0.0, 0.0)
        self.setup.rig.stop()
        self.command.force[:] = [0.0, 0.0, 0.0]

