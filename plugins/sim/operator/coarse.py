"""Coarse positioning under the microscope (SPEC §2 step 1)."""

from __future__ import annotations

from .core import Behaviour, SimOperator, behaviour

__all__ = ["CoarsePlace"]


@behaviour("coarse.place")
class CoarsePlace(Behaviour):
    """Bring both tips beside the chosen sphere by eye, then confirm.

    From the microscope's view of the sphere and of each tip the operator jogs the motorized
    stage (Tip I, to −x of the sphere) and turns the manual stage (Tip II, to +x), leaving a
    clearance to the sphere's equator, at a height judged by focus.
    """

    def start(self, op: SimOperator) -> None:
        super().start(op)
        sphere_id = op.task["sphere"]
        radius = op.scene[sphere_id]["radius"]
        sx, sy, _ = op.microscope.sphere(sphere_id)
        sim = op.controls.sim
        reach = radius + sim.coarse_clearance
        for name, side in (("I", -1.0), ("II", 1.0)):
            tx, ty, tz = op.microscope.tip(name)
            move = (sx + side * reach - tx, sy - ty, sim.coarse_height - tz)
            op.controls.move_tip(name, *move)
        op.memory["coarse_done_at"] = op.elapsed + 0.3

    def step(self, op: SimOperator, dt: float) -> None:
        if op.elapsed >= op.memory.get("coarse_done_at", 0.0):
            op.press("confirm")
            op.memory["coarse_done_at"] = float("inf")
