"""Automation ``vertical_stop``: placing's automatic stop (SPEC §3, Table III step F)."""

from __future__ import annotations

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["VerticalStop"]


class VerticalStop:
    """Hold the nanostage where placing found the force back at ``F0`` (m).

    The ``placed`` detector latches ``task.vertical_stop`` (the nanostage z at the crossing);
    the stage is held at the set-point of the leaf's entry in x and y and at that z, so
    the substrate no longer presses the sphere up beyond ``F0`` (no extra force reaches the
    object, the tips release easily). Without a latched stop the entry set-point is held.
    Never fires an event: the operator confirms the release.
    """

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.setpoint = list(run.setpoints[spec.actuator])
        stop = run.task.vertical_stop
        if stop == stop:
            self.setpoint[2] = stop

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        cmd.setpoint[:] = self.setpoint
        return None
