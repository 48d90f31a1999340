"""The fixed-rate tick loop: read → interlocks → sense → phase (drive, couplings,
detectors) → safety → write → observers; the machine is triggered only when an event fires.

Fail-safe order: the interlocks (``dualtip.supervisor.tick.interlock``) check each sample first;
when one trips, the supervisor enters ``fault`` *before* the phase runs, so the tick runs the hold
(``dualtip.supervisor.tick.hold``) and a NaN, infinite or stale sample never reaches a coupling. A
phase that raises (a plugin's coupling, detector or automation) faults likewise, and the hold
runs in the same tick. An automation whose set-point runs into its stage's travel faults.

Time comes from an injected clock: virtual on the simulated rig (as fast as it can), the
wall clock on hardware (sleep to just before the deadline, then spin; overruns counted).
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass

from dualtip.supervisor.machine.hierarchy import Supervisor
from dualtip.supervisor.rig import Reading, Setup
from dualtip.supervisor.tick.context import Command
from dualtip.supervisor.tick.interlock import Interlock
from dualtip.supervisor.tick.safety import Safety
from dualtip.supervisor.tick.signals import Sensing, Signals

__all__ = ["Loop", "LoopStats", "WallClock"]

TickObserver = Callable[[object, Signals, tuple, Command], None]


@dataclass(slots=True)
class LoopStats:
    ticks: int = 0
    overruns: int = 0
    consecutive_overruns: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    last_force_N: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Haptic force written on the last tick (before the loop's final hold), N."""


class WallClock:
    """Implements ``dualtip.supervisor.rig.Clock`` on ``time.perf_counter``.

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
        self.interlock = Interlock(run)
        self.command = Command()
        self.applied = [0.0, 0.0, 0.0]
        self._first: Reading | None = None
        self.observers = list(observers)
        self.max_time = max_time
        self.max_overruns = max_overruns
        self.stats = LoopStats()

    def start(self) -> None:
        """Initialise the actuators' set-points from the rig and enter the first phase.

        The sample read here is also the first tick's: a rig is sampled once per tick, so a
        replay of the recorded ticks starts from exactly what the run started from.
        """
        rig, run = self.setup.rig, self.supervisor.run
        reading = self._first = rig.read()
        reason = self.interlock.reading_fault(reading, self.setup.clock.now())
        run.setpoints["nanostage"][:] = reading.nanostage
        run.setpoints["motorized"][:] = reading.motorized
        self.sensing.update(reading, self.signals)
        self.supervisor.start(reading, self.setup.haptic.position())
        if reason is not None:
            self.supervisor.fail(reason)

    def tick(self) -> None:
        """One period of the loop."""
        setup, sup, sig, cmd = self.setup, self.supervisor, self.signals, self.command
        reading = self._first
        if reading is None:
            reading = setup.rig.read()
        else:
            self._first = None
        handle = setup.haptic.position()
        reason = (self.interlock.reading_fault(reading, setup.clock.now())
                  or self.interlock.handle_fault(handle))
        if reason is None:
            if self.sensing.update(reading, sig):
                reason = self.interlock.signal_fault(sig)
            else:
                reason = "measurement out of range"
        if reason is not None:
            sig.valid = False
            sup.fail(reason)
        try:
            event = sup.phase.step(reading, sig, handle, cmd, self.dt)
        except Exception as exc:  # a plugin failed: fault, and hold from this very tick
            event = self._phase_failed(exc, reading, handle)
        run = sup.run
        if self.safety.apply(cmd, run.setpoints) and sup.phase.automation is not None:
            sup.fail(f"{cmd.actuator} set-point reached its travel limit while "
                     f"{sup.phase.name} drove it")
        actuator = cmd.actuator
        if actuator is not None:
            sp = cmd.setpoint
            setup.rig.move(actuator, sp[0], sp[1], sp[2])
            run.setpoints[actuator][:] = sp
        force, applied = cmd.force, self.applied
        applied[0], applied[1], applied[2] = force[0], force[1], force[2]
        setup.haptic.apply_force(force[0], force[1], force[2])
        for observe in self.observers:
            observe(reading, sig, handle, cmd)
        command = setup.console.poll()
        if command is not None:
            sup.fire(command, reading, handle)
        if event is not None:
            sup.fire(event, reading, handle)

    def run(self) -> LoopStats:
        """Tick at the configured rate until the machine finishes or time runs out.

        The collector runs once and freezes the set-up's heap *before* the first reading, so
        the first tick follows ``start`` at once (the handle's clutch reference and the
        first sample are not a collection old: tens of ms on a large heap).
        """
        clock, stats, sup = self.setup.clock, self.stats, self.supervisor
        gc.collect()
        gc.freeze()
        wall0 = time.perf_counter()
        try:
            self.start()
            deadline = clock.now()
            while not sup.finished and deadline < self.max_time:
                self.tick()
                stats.ticks += 1
                deadline += self.dt
                if clock.realtime:
                    self._count_overrun(clock.now() - deadline)
                clock.wait_until(deadline)
        finally:
            gc.unfreeze()
            force = self.command.force
            stats.last_force_N = (force[0], force[1], force[2])
            stats.sim_time_s = clock.now()
            stats.wall_time_s = time.perf_counter() - wall0
            self._hold()
        return stats

    def _phase_failed(self, exc: Exception, reading, handle) -> str | None:
        """Fault on a phase's exception; the hold ramps from the last force applied."""
        sup, cmd = self.supervisor, self.command
        name = sup.phase.name
        force = self.applied
        cmd.force[0], cmd.force[1], cmd.force[2] = force[0], force[1], force[2]
        sup.fail(f"{type(exc).__name__} in {name}: {exc}")
        return sup.phase.step(reading, self.signals, handle, cmd, self.dt)

    def _count_overrun(self, late: float) -> None:
        stats = self.stats
        if late > 0.0:
            stats.overruns += 1
            stats.consecutive_overruns += 1
            if stats.consecutive_overruns >= self.max_overruns:
                self.supervisor.fail(
                    f"{stats.consecutive_overruns} consecutive overruns of the "
                    f"{self.dt * 1e3:g} ms tick (last {late * 1e3:.2f} ms late)")
        else:
            stats.consecutive_overruns = 0

    def _hold(self) -> None:
        """Leave the rig safe: zero haptic force, actuators held."""
        self.setup.haptic.apply_force(0.0, 0.0, 0.0)
        self.setup.rig.stop()
        self.command.force[:] = [0.0, 0.0, 0.0]

