"""Automations ``lower`` and ``retract``: finding the substrate under a tip, identifying its
amplitude curve on the way, and setting its height.

The descent is an approach curve (``dualtip.supervisor.estimation.amplitude``): ``lower``
records the driven height, the amplitude and the force every tick until the ``surface``
detector sees the tip press the substrate; ``retract`` fits the touch height from that
record on entry (and its amplitude curve off the tick, in by ``settled``), then raises the
tip to ``h0`` above the touch.
"""

from __future__ import annotations

import math

from dualtip.supervisor.estimation.amplitude import Approach, fit_curve, touch_and_samples
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.motion import start_point
from dualtip.supervisor.tick.offload import LATENCY, Job, ticks_for
from dualtip.supervisor.tick.signals import Signals

__all__ = ["CURVE_HIGH", "MAX_RISE", "RISE", "Lower", "Retract"]

CURVE_HIGH = 0.85
"""Amplitudes up to this fraction of ``A0`` enter the amplitude curve (nearer ``A0`` the
amplitude hardly depends on the gap)."""


def driven_z(actuator: str, reading: Reading, setpoint: list[float]) -> float:
    """Height of the driven point (m): the motorized stage's readback (closed loop, sampled
    with the amplitude), else the set-point sent on the previous tick (the piezotube has no
    readback; the sample read this tick shows the tube where that command put it)."""
    return reading.motorized[2] if actuator == "motorized" else setpoint[2]


RISE = 0.5e-6
"""m: how far ``lower`` raises a tip that is not free before it samples ``A0`` again."""
MAX_RISE = 5e-6
"""m: the most ``lower`` raises a tip looking for its free amplitude (then it takes what it
reads)."""


class Lower:
    """Measure the free amplitude A0 and force, then lower the tip at the approach speed,
    recording the approach.

    The first ``sample_time`` (s) averages the tip's amplitude and force far from any
    surface: the amplitude is the tip's ``A0`` for the task, the force the free reading the
    ``surface`` detector and the touch fit compare with. A tip is only free if it reads what
    it read free before: if the average is ``detect_drop`` below the largest ``A0`` this tip
    measured earlier in the run (a sphere, fallen or pushed, beside it), the tip rises by
    ``RISE`` at the approach speed and samples again, up to ``MAX_RISE`` (the note
    ``free_rise_<tip>`` says how far it rose). Then every tick adds ``(z, A, F)`` to the
    task's `Approach` for this tip; once the amplitude has dropped ``detect_drop`` below
    ``A0`` (the surface is within the oscillation's reach) the descent slows to
    ``curve_speed``, so that the curve gets more samples; the ``surface`` detector ends it.
    """

    sample_time = 0.02

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.tip, self.actuator = spec.tip, spec.actuator
        self.run = run
        self.setpoint = start_point(run, spec.actuator, reading)
        alignment = run.config.alignment
        self.speed, self.slow = alignment.approach_speed, alignment.curve_speed
        self.drop = alignment.detect_drop
        self.elapsed = 0.0
        self.total = 0.0
        self.force = 0.0
        self.samples = 0
        self.approach: Approach | None = None
        measured = [task.free_amplitude[spec.tip] for task in run.tasks
                    if spec.tip in task.free_amplitude]
        self.free_before = max(measured, default=math.nan)
        self.start = self.setpoint[2]
        self.rise_to = math.nan

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        if self.rise_to == self.rise_to:
            self.setpoint[2] = min(self.rise_to, self.setpoint[2] + self.speed * dt)
            if self.setpoint[2] >= self.rise_to:
                self.rise_to = math.nan
        elif self.approach is None and self.elapsed <= self.sample_time:
            self.elapsed += dt
            self.total += sig.amplitude
            self.force += sig.force
            self.samples += 1
        elif self.approach is None and self._not_free():
            self.rise_to = self.setpoint[2] + RISE
            self.elapsed = self.total = self.force = 0.0
            self.samples = 0
        else:
            task = self.run.task
            if self.approach is None:
                task.free_amplitude[self.tip] = self.total / max(self.samples, 1)
                self.approach = Approach(self.force / max(self.samples, 1))
                task.approaches[self.tip] = self.approach
                if self.setpoint[2] > self.start:
                    task.notes[f"free_rise_{self.tip}"] = self.setpoint[2] - self.start
            self.approach.add(driven_z(self.actuator, reading, self.setpoint), sig.amplitude,
                              sig.force)
            if sig.amplitude < task.free_amplitude[self.tip] - self.drop:
                self.speed = self.slow
            self.setpoint[2] -= self.speed * dt
        cmd.setpoint[:] = self.setpoint
        return None

    def _not_free(self) -> bool:
        """The sampled amplitude is ``detect_drop`` below this tip's earlier ``A0`` and the
        tip may still rise."""
        mean = self.total / max(self.samples, 1)
        return (mean < self.free_before - self.drop
                and self.setpoint[2] + RISE <= self.start + MAX_RISE)


class Retract:
    """Fit the approach, raise the tip to ``h0`` above the touch, settle, report ``settled``.

    On entry the tip's approach gives the touch height ``z_touch`` (the force line) at once:
    it sets the rise's target. Its amplitude curve (a spline fit, ≈ 3 ms, far more than a
    tick) is fitted off the tick (``dualtip.supervisor.tick.offload``): submitted on entry,
    it is kept as ``task.amplitude_curves[tip]`` on the ``ticks_for(offload.LATENCY)``-th
    tick after entry (20 ms of rig time) on a virtual clock, on the first tick from then on
    that has it on the wall clock; ``settled`` waits for it, so the curve is in before any
    later leaf reads it (none reads it during the retract, which lasts at least
    ``settle_time`` ≥ 0.25 s). An approach that cannot be fitted leaves no curve, the note
    ``approach_refused_<tip>`` saying why: found at once (no force line, too few samples
    for the curve: `amplitude.touch_and_samples`), the tip's present height is taken as the
    touch; found by the curve's fit itself (its solve failing, which no recorded approach
    has done), the touch height stays. The tip rises at the approach speed to ``z_touch +
    h0`` and waits ``settle_time`` (at least ``settle + average``). The height reached is
    noted as ``tip_height_<tip>`` (m above the substrate): for the motorized stage its
    readback averaged once settled, minus ``z_touch`` (its 50 nm resolution keeps it from
    landing exactly on ``h0``); for the piezotube, the command's rise (no readback).
    """

    settle = 0.05
    average = 0.2

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.tip, self.actuator = spec.tip, spec.actuator
        self.run = run
        self.alignment = run.config.alignment
        self.setpoint = list(run.setpoints[spec.actuator])
        self.curve_job: Job | None = None
        self.curve_due = ticks_for(LATENCY, run.dt)
        """Ticks until the curve's fit is due (then until it is taken)."""
        self.touch = self._fit(reading)
        self.target = self.touch + self.alignment.h0
        self.elapsed = 0.0
        self.arrived = math.inf
        self.z_high = 0.0
        self.high_samples = 0

    def _fit(self, reading: Reading) -> float:
        """The touch height (m), and the curve's fit submitted."""
        task, tip = self.run.task, self.tip
        approach = task.approaches.get(tip)
        try:
            if approach is None:
                raise ValueError("no approach recorded")
            high = CURVE_HIGH * task.free_amplitude[tip]
            touch, gaps, amplitudes = touch_and_samples(
                approach, high=high, stiffness=getattr(self.run.config.cantilevers, tip).k_n)
        except ValueError as refused:
            task.notes[f"approach_refused_{tip}"] = str(refused)
            return driven_z(self.actuator, reading, self.setpoint)
        task.notes[f"touch_z_{tip}"] = touch
        self.curve_job = self.run.offload.submit(fit_curve, gaps, amplitudes, high)
        return touch

    def _take_curve(self) -> None:
        """On or after the curve's due tick: keep it once it is in."""
        self.curve_due -= 1
        if self.curve_due > 0 or not self.run.offload.ready(self.curve_job):
            return
        job, self.curve_job = self.curve_job, None
        try:
            self.run.task.amplitude_curves[self.tip] = job.result()
        except ValueError as refused:
            self.run.task.notes[f"approach_refused_{self.tip}"] = str(refused)

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        if self.curve_job is not None:
            self._take_curve()
        self.elapsed += dt
        step = self.alignment.approach_speed * dt
        self.setpoint[2] = min(self.target, self.setpoint[2] + step)
        if self.setpoint[2] >= self.target and math.isinf(self.arrived):
            self.arrived = self.elapsed
        elif self.elapsed - self.arrived > self.settle:
            self.z_high += reading.motorized[2]
            self.high_samples += 1
        cmd.setpoint[:] = self.setpoint
        waited = self.elapsed - self.arrived
        if (waited >= self.alignment.settle_time and waited >= self.settle + self.average
                and self.curve_job is None):
            self._note_height()
            return "settled"
        return None

    def _note_height(self) -> None:
        if self.actuator == "motorized" and self.high_samples:
            height = self.z_high / self.high_samples - self.touch
        else:
            height = self.setpoint[2] - self.touch
        self.run.task.notes[f"tip_height_{self.tip}"] = height
