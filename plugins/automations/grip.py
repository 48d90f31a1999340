"""Automation ``record_grip``: the grip offset ``F0`` of the grasp (SPEC §2 step 4)."""

from __future__ import annotations

import math

from dualtip.supervisor.estimation.measurements import gripped
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["RecordGrip"]


class RecordGrip:
    """Hold still and average ``F_I0``, ``F_II0``, the nanostage and the motorized readback
    over ``record_time`` (s).

    Sets the task's grip, ``F0 = F_I0 + F_II0``, the pick-up position (the nanostage readback
    the sphere's displacement is measured from) and clears ``z_PO``; the scene estimate
    centres the sphere between the tips and carries it from here
    (``measurements.gripped``); then ``recorded``.
    """

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.run = run
        self.setpoint = list(run.setpoints[spec.actuator])
        self.duration = run.config.pick_place.record_time
        self.sums = [0.0] * 7
        self.samples = 0

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        cmd.setpoint[:] = self.setpoint
        sums, n, m = self.sums, reading.nanostage, reading.motorized
        for i, value in enumerate((sig.force_I, sig.force_II, n[0], n[1], n[2], m[0], m[1])):
            sums[i] += value
        self.samples += 1
        if self.samples * dt < self.duration:
            return None
        mean = [value / self.samples for value in sums]
        task = self.run.task
        task.grip = (mean[0], mean[1])
        task.grip_offset = sig.grip_offset = mean[0] + mean[1]
        task.pickup = (mean[2], mean[3], mean[4])
        task.pull_off_height = sig.pull_off_height = math.nan
        gripped(self.run, task.pickup, (mean[5], mean[6]), self.run.setpoints["piezotube"][0],
                sig.t)
        return "recorded"
