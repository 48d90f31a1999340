"""Automations ``lower`` and ``retract``: finding the substrate under a tip and setting its
height."""

from __future__ import annotations

import math

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.motion import start_point
from dualtip.supervisor.tick.signals import Signals

__all__ = ["Lower", "Retract"]

class Lower:
    """Measure the free amplitude A0, then lower the tip at the approach speed.

    The first ``sample_time`` (s) averages the tip's amplitude far from any surface; that
    mean is the tip's ``A0`` for the task. The ``surface`` detector ends the descent.
    """

    sample_time = 0.02

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.tip, self.actuator = spec.tip, spec.actuator
        self.run = run
        self.setpoint = start_point(run, spec.actuator, reading)
        self.speed = run.config.alignment.approach_speed
        self.elapsed = 0.0
        self.total = 0.0
        self.samples = 0

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        self.elapsed += dt
        if self.elapsed <= self.sample_time:
            self.total += sig.amplitude
            self.samples += 1
        else:
            if self.samples:
                self.run.task.free_amplitude[self.tip] = self.total / self.samples
                self.samples = 0
            self.setpoint[2] -= self.speed * dt
        cmd.setpoint[:] = self.setpoint
        return None


class Retract:
    """Settle, read the gap (≈ the amplitude near a surface), retract to ``h0`` above it.

    Tapping amplitude falls linearly with the gap below ``A0``, so the mean amplitude while
    stopped is the tip's height above the substrate. The tip then rises by ``h0 − gap`` at
    the approach speed and waits ``settle_time`` (at least ``settle + average``) before
    reporting ``settled``. The height actually reached is noted as ``tip_height_<tip>`` (m):
    the gap plus the rise of the driven point (the motorized readback averaged while
    stopped, before and after; the piezotube's command, having no readback), since a stage's
    resolution (50 nm for the motorized one) keeps it from landing exactly on ``h0``.
    """

    settle = 0.05
    average = 0.2

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.tip, self.actuator = spec.tip, spec.actuator
        self.run = run
        self.alignment = run.config.alignment
        self.setpoint = list(run.setpoints[spec.actuator])
        self.elapsed = 0.0
        self.total = 0.0
        self.samples = 0
        self.target = math.nan
        self.arrived = math.inf
        self.z_low = 0.0
        self.z_high = 0.0
        self.high_samples = 0

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        self.elapsed += dt
        if self.elapsed > self.settle and math.isnan(self.target):
            self.total += sig.amplitude
            self.z_low += self._driven_z(reading)
            self.samples += 1
            if self.elapsed >= self.settle + self.average:
                gap = self.total / self.samples
                self.z_low /= self.samples
                self.target = self.setpoint[2] + self.alignment.h0 - gap
                self.run.task.notes[f"substrate_gap_{self.tip}"] = gap
        elif not math.isnan(self.target):
            step = self.alignment.approach_speed * dt
            z = self.setpoint[2]
            self.setpoint[2] = min(self.target, z + step)
            if self.setpoint[2] >= self.target and math.isinf(self.arrived):
                self.arrived = self.elapsed
            elif self.elapsed - self.arrived > self.settle:
                self.z_high += self._driven_z(reading)
                self.high_samples += 1
        cmd.setpoint[:] = self.setpoint
        waited = self.elapsed - self.arrived
        if waited >= self.alignment.settle_time and waited >= self.settle + self.average:
            self._note_height()
            return "settled"
        return None

    def _driven_z(self, reading: Reading) -> float:
        """Height of the driven point (m): the motorized readback, else the command."""
        return reading.motorized[2] if self.actuator == "motorized" else self.setpoint[2]

    def _note_height(self) -> None:
        notes = self.run.task.notes
        gap = notes[f"substrate_gap_{self.tip}"]
        if self.high_samples:
            notes[f"tip_height_{self.tip}"] = gap + self.z_high / self.high_samples - self.z_low
