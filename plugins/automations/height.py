"""Automations ``lower`` and ``retract``: finding the substrate under a tip, identifying its
amplitude curve on the way, and setting its height.

The descent is an approach curve (``dualtip.supervisor.estimation.amplitude``): ``lower``
records the driven height, the amplitude and the force every tick until the ``surface``
detector sees the tip press the substrate; ``retract`` fits the touch height and the
amplitude curve from that record (off the tick, submitted on entry), then raises the tip to
``h0`` above the touch.
"""

from __future__ import annotations

import math

from dualtip.supervisor.estimation.amplitude import Approach, fit_approach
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

    The tip's approach gives the touch height ``z_touch`` (the force line) and the amplitude
    curve, kept as ``task.amplitude_curves[tip]``. The fit (`amplitude.fit_approach`: ≈ 3 ms
    for the curve, and 0.3–0.5 ms for the touch over a 9 000-sample descent on the loop's
    cold caches, both more than a 4 kHz tick) runs off the tick
    (``dualtip.supervisor.tick.offload``): submitted on entry, taken on the
    ``ticks_for(offload.LATENCY)``-th tick after it (20 ms of rig time) on a virtual clock,
    on the first tick from then on that has it on the wall clock. Meanwhile the tip rises at
    the approach speed towards a provisional target, ``h0`` above its pressed set-point at
    entry: below ``z_touch + h0`` by the press (``touch_force / k_n``, ≈ 0.1 µm) and, at
    2 µm/s, 0.51 µm further than the 40 nm the tip rises in 20 ms, so on a virtual clock the
    rise is the one it was with the fit on the entry tick; the fit taken, the target is
    ``z_touch + h0``. Nothing reads the curve before ``settled``, which waits for the fit.

    An approach that cannot be fitted leaves no curve, the note ``approach_refused_<tip>``
    saying why, and takes the tip's height at entry as the touch. The tip rises to
    ``z_touch + h0`` and waits ``settle_time`` (at least ``settle + average``). The height
    reached is noted as ``tip_height_<tip>`` (m above the substrate): for the motorized
    stage its readback averaged once settled, minus ``z_touch`` (its 50 nm resolution keeps
    it from landing exactly on ``h0``); for the piezotube, the command's rise (no readback).
    """

    settle = 0.05
    average = 0.2

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.tip, self.actuator = spec.tip, spec.actuator
        self.run = run
        self.alignment = run.config.alignment
        self.setpoint = list(run.setpoints[spec.actuator])
        self.entry_z = driven_z(self.actuator, reading, self.setpoint)
        """m: the touch taken if the approach cannot be fitted."""
        self.touch = math.nan
        self.target = self.setpoint[2] + self.alignment.h0
        """m: provisional until the fit is taken (class docstring)."""
        self.fit_job: Job | None = self._submit()
        self.fit_due = ticks_for(LATENCY, run.dt)
        """Ticks until the fit is due (then until it is taken)."""
        self.elapsed = 0.0
        self.arrived = math.inf
        self.z_high = 0.0
        self.high_samples = 0
        if self.fit_job is None:
            self._touched(self.entry_z)

    def _submit(self) -> Job | None:
        task, tip = self.run.task, self.tip
        approach = task.approaches.get(tip)
        if approach is None:
            task.notes[f"approach_refused_{tip}"] = "no approach recorded"
            return None
        return self.run.offload.submit(
            fit_approach, approach, high=CURVE_HIGH * task.free_amplitude[tip],
            stiffness=getattr(self.run.config.cantilevers, tip).k_n)

    def _take_fit(self) -> None:
        """On or after the fit's due tick: take it once it is in."""
        self.fit_due -= 1
        if self.fit_due > 0 or not self.run.offload.ready(self.fit_job):
            return
        job, self.fit_job = self.fit_job, None
        task, tip = self.run.task, self.tip
        try:
            touch, curve = job.result()
        except ValueError as refused:
            task.notes[f"approach_refused_{tip}"] = str(refused)
            self._touched(self.entry_z)
            return
        task.amplitude_curves[tip] = curve
        task.notes[f"touch_z_{tip}"] = touch
        self._touched(touch)

    def _touched(self, touch: float) -> None:
        self.touch = touch
        self.target = touch + self.alignment.h0

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        if self.fit_job is not None:
            self._take_fit()
        self.elapsed += dt
        step = self.alignment.approach_speed * dt
        self.setpoint[2] = min(self.target, self.setpoint[2] + step)
        if (self.setpoint[2] >= self.target and math.isinf(self.arrived)
                and self.fit_job is None):
            self.arrived = self.elapsed
        elif self.elapsed - self.arrived > self.settle:
            self.z_high += reading.motorized[2]
            self.high_samples += 1
        cmd.setpoint[:] = self.setpoint
        waited = self.elapsed - self.arrived
        if waited >= self.alignment.settle_time and waited >= self.settle + self.average:
            self._note_height()
            return "settled"
        return None

    def _note_height(self) -> None:
        if self.actuator == "motorized" and self.high_samples:
            height = self.z_high / self.high_samples - self.touch
        else:
            height = self.setpoint[2] - self.touch
        self.run.task.notes[f"tip_height_{self.tip}"] = height
