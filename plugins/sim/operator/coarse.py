"""Coarse positioning under the microscope (SPEC §2 step 1)."""

from __future__ import annotations

from dualtip.plugins.sim.operator.core import LOOK, Behaviour, SimOperator, behaviour

__all__ = ["CoarsePlace", "CoarsePlaceI"]

MOVE_TIME = 0.1
"""s: the operator waits this long for a jog to finish (the motorized stage settles in
50 ms) before the next one."""
CLEARANCE = 1e-6
"""m: how far above the highest sphere top the operator carries the tips over the sample."""


@behaviour("coarse.place")
class CoarsePlace(Behaviour):
    """Bring both tips beside the chosen sphere by eye, then confirm.

    From a look (``LOOK`` frames, fresh each time) at the sphere and, before each jog, at
    each tip, the operator jogs the motorized stage (Tip I, to −x of the sphere) and turns
    the manual stage (Tip II, to +x), leaving a clearance to the sphere's equator, at a
    height judged by focus. Other spheres may lie between a tip and its destination, so the
    tips are first raised above every sphere (two layers of the largest in the scene map,
    plus ``CLEARANCE``), carried over, then lowered (three jogs, both tips at once): a jog
    is a straight line and would roll any sphere in its way.
    """

    tips = (("I", -1.0), ("II", 1.0))
    parked = ()

    def start(self, op: SimOperator) -> None:
        super().start(op)
        sphere_id = op.task["sphere"]
        radius = op.scene[sphere_id]["radius"]
        sx, sy, _ = op.microscope.sphere(sphere_id, frames=LOOK)
        controls = op.controls
        reach = radius + controls.coarse_clearance
        over = 4.0 * max(s["radius"] for s in op.scene.values()) + CLEARANCE
        placed = [(name, sx + side * reach, sy) for name, side in self.tips]
        self.jogs = [
            [(name, None, None, over) for name, _, _ in placed]
            + [(name, None, None, over) for name in self.parked],
            [(name, x, y, over) for name, x, y in placed],
            [(name, x, y, controls.coarse_height) for name, x, y in placed],
        ]
        self.next_at = 0.0

    def step(self, op: SimOperator, dt: float) -> None:
        if op.elapsed < self.next_at:
            return
        if not self.jogs:
            op.press("confirm")
            self.next_at = float("inf")
            return
        for name, x, y, z in self.jogs.pop(0):
            tx, ty, tz = op.microscope.tip(name, frames=LOOK)
            op.controls.move_tip(name, 0.0 if x is None else x - tx,
                                 0.0 if y is None else y - ty, z - tz)
        self.next_at = op.elapsed + MOVE_TIME


@behaviour("coarseI.place")
class CoarsePlaceI(CoarsePlace):
    """Push task: Tip I beside the sphere on its −x side (it pushes towards +x); Tip II,
    not needed, is raised above the spheres and left there."""

    tips = (("I", -1.0),)
    parked = ("II",)
