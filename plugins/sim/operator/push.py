"""Pushing a sphere along the substrate with Tip I (issue 5 item 2)."""

from __future__ import annotations

from dualtip.plugins.sim.operator.core import Behaviour, SimOperator, behaviour

__all__ = ["Push"]

PUSH_SPEED = 0.5e-6
"""m/s of tip motion: a slow, steady push (1 mm/s of handle at α_d = 5e-4)."""


@behaviour("push.push")
class Push(Behaviour):
    """Lean on the sphere and move the hand steadily towards +x, relaxed in y (the guide
    keeps the tip on the push line), until the supervisor stops following the handle.

    The felt repulsion (≈ 1 N while in contact) deflects the hand by force/stiffness; the
    hand's intent keeps moving, so the tip advances at ``PUSH_SPEED``.
    """

    def step(self, op: SimOperator, dt: float) -> None:
        op.intent[1] = op.hand[1]
        op.intent[0] += PUSH_SPEED * dt / op.alpha_d
