"""Re-centring the open-loop piezotube between tasks (coarse positioning).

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

__all__ = ["Centre"]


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
