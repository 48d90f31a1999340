"""The simulated operator: a hand on the haptic handle and eyes on the screen and microscope.

The operator perceives what a person would: the force on the handle, their own hand's
position, the supervisor's screen (phase, prompt, the displayed readings of the driven
point) and the microscope's coarse view. It never reads the simulator's ground truth.
Behaviours are registered per phase (the leaf state's name without its task prefix).
"""

from __future__ import annotations

from dualtip.plugins.sim.operator.core import BEHAVIOURS, Behaviour, SimOperator, behaviour

__all__ = ["BEHAVIOURS", "Behaviour", "SimOperator", "behaviour", "register"]


def register() -> None:
    """Import the built-in behaviours (each module registers itself)."""
    from dualtip.plugins.sim.operator import alignment, coarse, pickplace, push  # noqa: F401
