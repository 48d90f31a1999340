"""Automation ``back_off``: Tip I withdraws after a push (``dualtip.plugins.phases.push``)."""

from __future__ import annotations

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.motion import AxisMove
from dualtip.supervisor.tick.signals import Signals

__all__ = ["BackOff"]


class BackOff:
    """Withdraw the tip by ``push.back_off`` against its approach, at the approach speed
    (the nanostage moves the sample, so its set-point moves along the approach), settle,
    mark the task ``pushed`` (``untouched`` when the push ran out its overtravel without
    feeling the touch it sought: ``notes["push_untouched"]``) and report ``backed``."""

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.run = run
        setpoint = list(run.setpoints[spec.actuator])
        approach = 1.0 if spec.tip == "I" else -1.0
        alignment = run.config.alignment
        self.motion = AxisMove(setpoint, 0, setpoint[0] + approach * run.config.push.back_off,
                               alignment.approach_speed, alignment.settle_time)

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        if not self.motion.advance(cmd, dt):
            return None
        task = self.run.task
        task.outcome = "untouched" if "push_untouched" in task.notes else "pushed"
        return "backed"
