"""Re-centring the piezotube and the nanostage's z between tasks (coarse positioning).

Each alignment and grasp moves Tip II's piezotube by a few µm towards −x; over several
tasks the command would run into its ±5 µm travel. While the operator positions the tips
under the microscope the supervisor brings the tube back to the centre of its travel, z
first (the tip rises, away from the substrate and the spheres), then x–y, at the tube's
maximum step per tick. The operator places Tip II afterwards, by the microscope.

Imported by ``supervisor.phase`` so that it registers.
"""

from __future__ import annotations

from .automation import automation
from .context import Command, RunContext
from .plan import LeafSpec
from .rig import Reading
from .signals import Signals

__all__ = ["Centre", "Level"]


@automation("centre")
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


@automation("level")
class Level:
    """Bring the nanostage's z back to the centre of its travel, x–y held, then settle and
    report ``levelled``.

    Each placement ends with the stage a little lower than at the pick-up (the sphere hangs
    ≈ 0.25 µm lower in the grip after the pull-off and is set down from there); over several
    tasks this would eat the ±5 µm of z a lift needs. Run once the tips are placed at the
    coarse height (the sample rises by that creep, far below the tips' clearance).
    """

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.setpoint = list(run.setpoints[spec.actuator])
        self.step_size = getattr(run.config.stages, spec.actuator).max_step
        self.settle = run.config.alignment.settle_time
        self.waited = 0.0

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        sp, step = self.setpoint, self.step_size
        sp[2] = min(max(0.0, sp[2] - step), sp[2] + step)
        cmd.setpoint[:] = sp
        if sp[2] != 0.0:
            return None
        self.waited += dt
        return "levelled" if self.waited >= self.settle else None
