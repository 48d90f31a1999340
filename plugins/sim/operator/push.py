"""Pushing a sphere along the substrate with Tip I (issue 5 item 2)."""

from __future__ import annotations

from dualtip.plugins.sim.operator.core import Behaviour, SimOperator, behaviour

__all__ = ["Push", "Seek"]

PUSH_SPEED = 0.5e-6
"""m/s of tip motion: a slow, steady push (1 mm/s of handle at α_d = 5e-4)."""
SEEK_SPEED = 0.1e-6
"""m/s of tip motion once the screen asks to push slowly (``push.seek``)."""


@behaviour("push.push")
class Push(Behaviour):
    """Lean on the sphere and move the hand steadily towards +x, relaxed in y (the guide
    keeps the tip on the push line), until the supervisor stops following the handle.

    The felt repulsion (≈ 1 N while in contact) deflects the hand by force/stiffness; the
    hand's intent keeps moving, so the tip advances at ``speed`` (m/s).
    """

    speed = PUSH_SPEED

    def step(self, op: SimOperator, dt: float) -> None:
        op.intent[1] = op.hand[1]
        op.intent[0] += self.speed * dt / op.alpha_d


@behaviour("push.seek")
class Seek(Push):
    """The screen asks to push slowly while the touch is sought: the hand goes on from where
    it was (its lean on the sphere kept), at ``SEEK_SPEED``."""

    speed = SEEK_SPEED

    def start(self, op: SimOperator) -> None:
        """Keep the intent the push left: the lean is not let go of."""
