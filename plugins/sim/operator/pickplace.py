"""Grasp, lift, transport, place and release, as a person following the feedback would.

The operator squeezes Tip II onto the sphere until the screen shows the grip force, lifts
(assist: pushes up gently and lets the repulsion help; feel: pulls up against the
attraction), transports horizontally to the target (feel: at its transport height, or at
its stacking height over the first layer when the task places onto spheres; slowing down
over the last micrometre), steering until the screen shows the carried sphere on the
target (``op.display.sphere``, the supervisor's estimate of its centre, against
``op.display.target``, the task's target as the supervisor resolved it), lowers until the
vertical stop and confirms the release.
"""

from __future__ import annotations

import math

from dualtip.plugins.sim.operator.core import Behaviour, SimOperator, behaviour

__all__ = ["Lost", "PickPlace", "Squeeze"]

SCREEN_TAU = 0.3
"""s: how quickly the operator corrects what the screen shows (about one reaction)."""
REFLEX = 0.1
"""s: lag of the hand's pull behind the force it feels."""
ARRIVED = 5e-9
"""m: displayed distance between the carried sphere and the target the operator accepts."""
SLOW_WITHIN = 1e-6
"""m (at the sphere): the hand slows to its fine speed this close to where it is going, so
that it does not overshoot into a neighbour the target lies beside."""


@behaviour("grasp.squeeze")
class Squeeze(Behaviour):
    """Drive Tip II (−x) slowly until the summed force on screen reaches the grip."""

    def start(self, op: SimOperator) -> None:
        super().start(op)
        op.memory["gripped"] = False

    def step(self, op: SimOperator, dt: float) -> None:
        if op.memory["gripped"]:
            return
        if op.display.force <= -op.habits.grip_force:
            self._plan(op)
            op.press("confirm")
            return
        op.intent[0] -= 0.5 * op.habits.fine_speed * dt

    @staticmethod
    def _plan(op: SimOperator) -> None:
        """Gripped: forget the last carry; the screen will show where to go."""
        memory = op.memory
        memory["gripped"] = True
        memory["placing"] = False
        memory["arrived_for"] = 0.0
        memory["near"] = False
        memory.pop("handle_goal", None)
        memory.pop("lift", None)


@behaviour(*(f"pickplace.{leaf}" for leaf in ("A", "AB", "BC", "CD", "D", "DE", "E", "EF", "F")))
class PickPlace(Behaviour):
    """One plan across the Table III sub-states; what to do next depends on the step shown."""

    def start(self, op: SimOperator) -> None:
        """Carry on with the hand as it is (a new sub-state does not interrupt the motion)."""

    def step(self, op: SimOperator, dt: float) -> None:
        phase = op.phase.partition(".")[2]
        feel = op.task.get("feedback") == "feel"
        if phase in ("A", "AB"):
            self._lift(op, dt, feel)
        elif phase == "F":
            op.intent[2] = op.hand[2]
            if op.elapsed >= op.habits.reaction_time + op.habits.settle:
                op.press("confirm")
                op.elapsed = -math.inf
        else:
            self._carry(op, dt, feel)

    def _lift(self, op: SimOperator, dt: float, feel: bool) -> None:
        """Move up at the fine speed; in feel, also pull against the attraction felt.

        The pull follows the felt force with a reflex lag (``REFLEX``), so at pull-off the
        hand jerks up a little before it lets go of its pull.
        """
        memory = op.memory
        lift = memory.setdefault("lift", [op.intent[2], 0.0])
        lift[0] += op.habits.fine_speed * dt
        if feel:
            lift[1] += (-op.felt[2] / op.habits.stiffness - lift[1]) * dt / REFLEX
        op.intent[2] = lift[0] + lift[1]

    def _carry(self, op: SimOperator, dt: float, feel: bool) -> None:
        display, memory = op.display, op.memory
        if memory["placing"]:
            op.intent[2] -= op.habits.fine_speed * dt
        elif feel:
            stacking = op.task.get("place_on") == "spheres"
            height = _stack_height(op) if stacking else op.habits.transport_height
            error = height - display.tip_z
            op.intent[2] += error / op.alpha_d * dt / SCREEN_TAU
        else:
            op.intent[2] = op.hand[2]
        (tx, ty, _), (sx, sy, _) = display.target, display.sphere
        ex, ey = tx - sx, ty - sy
        distance = math.hypot(ex, ey)
        if "handle_goal" not in memory:
            memory["handle_goal"] = (op.intent[0] + ex / op.alpha_d, op.intent[1] + ey / op.alpha_d)
        gx, gy = memory["handle_goal"]
        if not memory.get("near"):
            left = math.hypot(gx - op.intent[0], gy - op.intent[1]) * op.alpha_d
            speed = op.habits.speed if left > SLOW_WITHIN else op.habits.fine_speed
            memory["near"] = op.move_towards((gx, gy, op.intent[2]), dt, speed)
        else:
            op.intent[0] += ex / op.alpha_d * dt / SCREEN_TAU
            op.intent[1] += ey / op.alpha_d * dt / SCREEN_TAU
        memory["arrived_for"] = memory["arrived_for"] + dt if distance < ARRIVED else 0.0
        if memory["arrived_for"] >= op.habits.settle:
            memory["placing"] = True


@behaviour("pickplace.lost")
class Lost(Behaviour):
    """The sphere slipped out: ask to re-align and pick it again."""

    def start(self, op: SimOperator) -> None:
        super().start(op)
        op.press("again")


def _stack_height(op: SimOperator) -> float:
    """Feel, placing onto spheres: the lift (m) that carries the sphere's bottom
    ``stack_clearance`` over the tallest other sphere, from the radii the protocol gives (the
    stage's z travel may cap it)."""
    carried = op.task["sphere"]
    tallest = max((2.0 * s["radius"] for name, s in op.scene.items() if name != carried),
                  default=0.0)
    return tallest + op.habits.stack_clearance
