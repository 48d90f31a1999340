"""Re-centring the piezotube and the nanostage's z between tasks (coarse positioning).

Each alignment and grasp moves Tip II's piezotube by a few µm towards −x; over several
tasks the command would run into its ±5 µm travel. While the operator positions the tips
under the microscope the supervisor brings the tube back to the centre of its travel, z
first (the tip rises, away from the substrate and the spheres), then x–y, at the tube's
maximum step per tick. The operator places Tip II afterwards, by the microscope.

Imported by ``dualtip.supervisor.tick.phase`` so that it registers.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["Centre", "Level"]


class Centre:
    """Move the leaf's actuator set-point to (0, 0, 0), z first; no event (the operator
    confirms the leaf)."""

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.setpoint = list(run.setpoints[spec.actuator])
        self.step_size = getattr(run.config.stages, spec.actuator).max_step

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        sp, step = self.setpoint, self.step_size
        axes = (2,) if sp[2] != 0.0 else (0, 1)
        for axis in axes:
            sp[axis] = min(max(0.0, sp[axis] - step), sp[axis] + step)
        cmd.setpoint[:] = sp
        return None


class Level:
    """Bring the nanostage's z to its level for the task, x–y held, then settle and report
    ``levelled``.

    The level is the centre of the z travel, or ``alignment.stack_level`` above it for a
    task that places onto spheres: lifting moves the stage down, so a stack's higher
    transport gets that much more travel. Each placement also ends with the stage a little
    lower than at the pick-up (the sphere hangs ≈ 0.25 µm lower in the grip after the
    pull-off); levelling keeps that creep from eating the lift's travel. Run once the tips
    are placed at the coarse height: raising the sample brings the substrate towards them,
    so if either tip's amplitude drops ``alignment.detect_drop`` below what it read when the
    level began (a surface within reach of its oscillation) the rise is given up and the
    sample goes back down by ``2·h0``, clear of the tip, before the substrate detection
    measures the free amplitudes.
    """

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        alignment = run.config.alignment
        self.setpoint = list(run.setpoints[spec.actuator])
        self.step_size = getattr(run.config.stages, spec.actuator).max_step
        stacking = getattr(run.task.task, "place_on", "substrate") == "spheres"
        self.level = alignment.stack_level if stacking else 0.0
        self.drop = alignment.detect_drop
        self.retreat = 2.0 * alignment.h0
        self.settle = alignment.settle_time
        self.free: tuple[float, float] | None = None
        self.waited = 0.0

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        sp, step, level = self.setpoint, self.step_size, self.level
        if self.free is None:
            self.free = (sig.amplitude_I, sig.amplitude_II)
        elif sp[2] < level and (sig.amplitude_I < self.free[0] - self.drop
                                or sig.amplitude_II < self.free[1] - self.drop):
            self.level = level = max(0.0, sp[2] - self.retreat)
        sp[2] = min(max(level, sp[2] - step), sp[2] + step)
        cmd.setpoint[:] = sp
        if sp[2] != level:
            return None
        self.waited += dt
        return "levelled" if self.waited >= self.settle else None
