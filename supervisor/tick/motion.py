"""Set-point motions shared by automations (motions the supervisor performs itself).

An automation is built when its leaf is entered (``factory(spec, run, reading)``) and
called every tick as ``automation(reading, signals, command, dt)`` with explicit ``dt`` (s);
it writes the set-point of its leaf's actuator into the command and may return an event
name. The built-in automations live in ``dualtip.plugins.automations``.
"""

from __future__ import annotations

import math

from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext

__all__ = ["AxisMove", "start_point"]


def start_point(run: RunContext, actuator: str, reading: Reading) -> list[float]:
    """Where an automation starts: the stage readback if it has one, else its last set-point."""
    if actuator == "motorized":
        return list(reading.motorized)
    if actuator == "nanostage":
        return list(reading.nanostage)
    return list(run.setpoints[actuator])


class AxisMove:
    """Move one axis of an actuator's set-point to ``target`` (m) at ``speed`` (m/s), then
    wait ``settle`` (s); ``advance`` is True from the tick the wait is over.

    The shared motion of the automations that end a task's contact with its sphere (the
    tips parting on release, Tip I backing off after a push).
    """

    __slots__ = ("axis", "setpoint", "settle", "speed", "target", "waited")

    def __init__(self, setpoint: list[float], axis: int, target: float, speed: float,
                 settle: float):
        self.setpoint, self.axis, self.target = setpoint, axis, target
        self.speed, self.settle = speed, settle
        self.waited = 0.0

    def advance(self, cmd: Command, dt: float) -> bool:
        sp, axis, target = self.setpoint, self.axis, self.target
        remaining = target - sp[axis]
        step = self.speed * dt
        sp[axis] = target if abs(remaining) <= step else sp[axis] + math.copysign(step, remaining)
        cmd.setpoint[:] = sp
        if sp[axis] != target:
            return False
        self.waited += dt
        return self.waited >= self.settle
