"""The fixed-rate tick loop: read → interlocks → sense → phase (drive, couplings,
detectors) → safety → write → observers; the machine is triggered only when an event fires.

Fail-safe order: the interlocks (``dualtip.supervisor.tick.interlock``) check each sample first;
when one trips, the supervisor enters ``fault`` *before* the phase runs, so the tick runs the hold
(``dualtip.supervisor.tick.hold``) and a NaN, infinite or stale sample never reaches a coupling. A
phase in which a plugin misbehaves (``dualtip.supervisor.tick.phase``: it raises, returns a
non-finite or non-float value, changes a measurement) or finds the rig at fault (``RigFault``)
faults likewise, and the hold runs in the same tick. An automation whose set-point runs into
its stage's travel faults, and that set-point is not written. Every ending, finished or
stopped, winds down through the same hold (``dualtip.supervisor.tick.ending``).

Time comes from an injected clock: virtual on the simulated rig (as fast as it can), the
wall clock on hardware (``dualtip.supervisor.tick.pacing``: sleep to just before the deadline,
then spin, as the period and the thread's scheduling allow; overruns counted).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from dualtip.supervisor.machine.hierarchy import Supervisor
from dualtip.supervisor.registry import describe
from dualtip.supervisor.rig import Reading, Setup
from dualtip.supervisor.tick.collector import IdleCollector
from dualtip.supervisor.tick.context import Command
from dualtip.supervisor.tick.ending import TIME_LIMIT, RunEnded, ending_on_signals
from dualtip.supervisor.tick.faults import PluginFault, RigFault
from dualtip.supervisor.tick.hold import Hold
from dualtip.supervisor.tick.interlock import Interlock
from dualtip.supervisor.tick.pacing import WallClock
from dualtip.supervisor.tick.safety import Safety
from dualtip.supervisor.tick.signals import Sensing, Signals
from dualtip.supervisor.tick.threads import short_switches, single_threaded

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
    """Haptic force written last, once the ending's ramp is over (zero unless writing it
    failed), N."""
    ramp_ticks: int = 0
    """Ticks of the ending's ramp (``Loop.wind_down``), not counted in ``ticks``."""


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
        self.idlers: list[Callable[[float], None]] = []
        """Called between ticks with the time left before the next deadline (s; ``inf`` on a
        virtual clock), after the offload: the recorder's sends (``records.hdf5``)."""
        self.max_time = max_time
        self.max_overruns = max_overruns
        self.stats = LoopStats()
        self.ending: str | None = None
        """Why the run was stopped before it finished (time limit, signal, quit, an
        exception), or None."""
        self._between = False  # the clock is waiting between two ticks
        self._winding = False  # the ending's ramp has begun

    def request_end(self, reason: str) -> None:
        """Stop the run for ``reason`` (a signal's handler calls it): between ticks at once
        (raises ``RunEnded``), during a tick once it is over; never during the ramp."""
        if self._winding:
            return
        if self.ending is None:
            self.ending = reason
        if self._between:
            raise RunEnded(reason)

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
        elif reading.t > sup.deadline and sup.pending is None:
            sup.timed_out()
        try:
            event = sup.phase.step(reading, sig, handle, cmd, self.dt)
        except (PluginFault, RigFault) as exc:  # fault, and hold from this very tick
            event = self._phase_failed(str(exc), reading, handle)
        except BaseException as exc:  # the phase's own code, or a plugin's exception escaping
            event = self._phase_failed(f"{describe(exc)} in {sup.phase.name}", reading, handle)
        run = sup.run
        if self.safety.apply(cmd, run.setpoints) and sup.phase.automation is not None:
            sup.fail(f"{cmd.actuator} set-point reached its travel limit while "
                     f"{sup.phase.name} drove it")
            cmd.actuator = None  # a fault writes no further set-point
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
        """Tick at the configured rate until the machine finishes or the run is stopped,
        then wind down (``dualtip.supervisor.tick.ending``).

        The collector runs once and freezes the set-up's heap *before* the first reading, so
        the first tick follows ``start`` at once (the handle's clutch reference and the
        first sample are not a collection old: tens of ms on a large heap); then it is off
        while the loop ticks and collects only between ticks, when the wall clock leaves
        room (``dualtip.supervisor.tick.collector``). A clock with ``pace`` (the wall clock)
        is told the period first, on this thread, so it paces for the scheduling the thread
        has (``dualtip.supervisor.tick.pacing``). Between ticks the run's offload sends or
        computes what the tick submitted (``dualtip.supervisor.tick.offload``: a helper
        process on the wall clock, told the time left before the next deadline so that it
        sends only where there is room, this thread on a virtual one), then the ``idlers``
        (the recorder's sends to its writer process, likewise). The process's BLAS runs
        single-threaded meanwhile, and on the wall clock the interpreter's switch interval is
        0.1 ms, so no thread beside the loop keeps it waiting for the interpreter's lock
        (``dualtip.supervisor.tick.threads``; ``prepare`` imported the fits' SciPy, so that
        no tick imports it). The signal handlers are installed first, so a Ctrl-C while
        these are set up ends the run as one while it ticks would. Nothing raised in the loop
        escapes it: an exception becomes the run's ``ending``.
        """
        clock, stats, sup = self.setup.clock, self.stats, self.supervisor
        pace = getattr(clock, "pace", None)
        if pace is not None:
            pace(self.dt)
        offload = sup.run.offload
        switches = short_switches() if clock.realtime else contextlib.nullcontext()
        with (ending_on_signals(self), offload.serving(helper=clock.realtime),
              single_threaded(), switches, IdleCollector() as collector):
            wall0 = time.perf_counter()
            deadline = 0.0
            try:
                try:
                    self.start()
                    deadline = clock.now()
                    while not sup.finished and self.ending is None:
                        if not deadline < self.max_time:
                            self.ending = TIME_LIMIT
                            break
                        self.tick()
                        stats.ticks += 1
                        deadline += self.dt
                        if clock.realtime:
                            offload.idle(deadline - clock.now())
                            for idle in self.idlers:
                                idle(deadline - clock.now())
                            spare = deadline - clock.now()
                            self._count_overrun(-spare)
                            collector.idle(spare)
                        else:
                            offload.idle()
                            for idle in self.idlers:
                                idle(math.inf)
                            collector.idle(math.inf)
                        self._between = True
                        clock.wait_until(deadline)
                        self._between = False
                except RunEnded as ended:
                    self.ending = ended.reason
                except BaseException as exc:  # anywhere in the loop: stop, then hold
                    self.ending = f"{describe(exc)} (the run stopped in {sup.state})"
                finally:
                    self._between = False
                self.wind_down(deadline)
            finally:
                stats.wall_time_s = time.perf_counter() - wall0
        return stats

    def wind_down(self, deadline: float) -> None:
        """The one ending: ramp the haptic force from the last one applied to zero over
        ``safety.fault_ramp``, one tick a period, writing no set-point; then stop the rig.

        A fault whose hold has already ramped the force to zero needs no ramp. Each ramp
        tick reads the rig (the simulated world runs on, the recorder sees the ramp) when it
        can; a failing read or observer does not stop the ramp, a failing device or clock
        ends it with a last zero force.
        """
        self._winding = True
        setup, cmd, stats = self.setup, self.command, self.stats
        cmd.actuator = None
        force = cmd.force
        force[0], force[1], force[2] = self.applied
        hold = Hold("ending", "", self.supervisor.run.config.safety.fault_ramp)
        try:
            if force[0] != 0.0 or force[1] != 0.0 or force[2] != 0.0:
                while not hold.settled:
                    reading, handle = self._ramp_reading()
                    hold.step(reading, self.signals, handle, cmd, self.dt)
                    self._apply(force)
                    if reading is not None:
                        self._observe(reading, handle)
                    stats.ramp_ticks += 1
                    deadline += self.dt
                    setup.clock.wait_until(deadline)
        except BaseException as exc:  # the device or the clock failed: zero at once
            if self.ending is None:
                self.ending = f"{describe(exc)} while ramping the force down"
        force[0] = force[1] = force[2] = 0.0
        for last in (self._apply, lambda _: setup.rig.stop()):
            try:
                last(force)
            except Exception as exc:
                if self.ending is None:
                    self.ending = f"{describe(exc)} while leaving the rig safe"
        stats.last_force_N = (self.applied[0], self.applied[1], self.applied[2])
        stats.sim_time_s = self._now(setup.clock)

    def _ramp_reading(self):
        try:
            reading = self.setup.rig.read()
            handle = self.setup.haptic.position()
            if not self.sensing.update(reading, self.signals):
                self.signals.valid = False
        except Exception:  # a broken rig still gets its force ramped down
            return None, (0.0, 0.0, 0.0)
        return reading, handle

    def _apply(self, force: list[float]) -> None:
        applied = self.applied
        self.setup.haptic.apply_force(force[0], force[1], force[2])
        applied[0], applied[1], applied[2] = force[0], force[1], force[2]

    def _observe(self, reading, handle) -> None:
        for observe in self.observers:
            try:
                observe(reading, self.signals, handle, self.command)
            except Exception:  # an observer cannot stop the ramp
                continue

    @staticmethod
    def _now(clock) -> float:
        try:
            return clock.now()
        except Exception:
            return math.nan

    def _phase_failed(self, reason: str, reading, handle) -> str | None:
        """Fault for ``reason``; the hold ramps from the last force applied."""
        sup, cmd = self.supervisor, self.command
        force = self.applied
        cmd.force[0], cmd.force[1], cmd.force[2] = force[0], force[1], force[2]
        sup.fail(reason)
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
