"""Eq. 4: the virtual guide on y, a spring to the grasp line once it exists."""

from __future__ import annotations

__all__ = ["GraspLineY"]


class GraspLineY:
    """``F_y = −k_y (y − y0)`` (N) with ``y = signals.tip_y`` and ``y0 = signals.grasp_line``
    (m, the same tip's frame); no force while ``y0`` does not exist (nan).

    Restoring: the handle is pulled back towards the grasp line from either side.
    """

    __slots__ = ("axis", "k_y")

    def __init__(self, params, axis: str):
        self.axis = axis
        self.k_y = params.k_y

    def __call__(self, signals, dt: float) -> float:
        line = signals.grasp_line
        if line != line:  # nan: no guide yet
            return 0.0
        return -self.k_y * (signals.tip_y - line)

    def reset(self) -> None:
        """Nothing latched: the grasp line lives in the task context."""

    def __repr__(self) -> str:
        return f"GraspLineY(axis={self.axis!r}, k_y={self.k_y:g} N/m)"
