"""Eq. 4: the virtual guide on y, a spring to the grasp line once it exists."""

from __future__ import annotations

import math

__all__ = ["ENGAGE_RATE", "GraspLineY"]

ENGAGE_RATE = 10.0
"""N/s: the fastest the guide's anchor may change the force on a handle held still."""


class GraspLineY:
    """``F_y = −k_y (y − y_a)`` (N) with ``y = signals.tip_y`` and the anchor ``y_a`` (m, the
    same tip's frame) on its way to the grasp line ``y0 = signals.grasp_line``; no force
    while ``y0`` does not exist (nan).

    Restoring: the handle is pulled back towards the grasp line from either side.

    **Engagement: a ramped anchor.** The guide appears when the fit is made, usually with
    the tip a micrometre or two off ``y0``: a spring of ``k_y`` = 10⁷ N/m switched on there
    would ask for tens of N, be clamped at 3 N and ring. So the anchor starts where the tip
    is when the guide first acts in this leaf (no force) and moves to ``y0`` at
    ``ENGAGE_RATE / k_y`` (m/s; 1 µm/s at the paper's ``k_y``): on a handle held still the
    force grows by at most ``ENGAGE_RATE``, and a handle that follows is drawn onto the line
    in a second or two, at the full stiffness throughout (the guide feels as stiff as Eq. 4
    says; only its rest position is ramped). A new line (a refit) is reached the same way.
    """

    __slots__ = ("_anchor", "axis", "k_y")

    def __init__(self, params, axis: str):
        self.axis = axis
        self.k_y = params.k_y
        self._anchor = math.nan

    def __call__(self, signals, dt: float) -> float:
        line = signals.grasp_line
        if line != line:  # nan: no guide yet
            return 0.0
        y, anchor = signals.tip_y, self._anchor
        if anchor != anchor:
            anchor = y
        k_y = self.k_y
        if k_y > 0.0:  # the anchor steps towards the line, at most ``step`` (m) a tick
            step = ENGAGE_RATE * dt / k_y
            low, high = anchor - step, anchor + step
            anchor = line
            if low > anchor:  # min(max(line, low), high), compared as they compare
                anchor = low
            if high < anchor:
                anchor = high
        self._anchor = anchor
        return -k_y * (y - anchor)

    def reset(self) -> None:
        """Forget the anchor: the guide engages from the tip's position again."""
        self._anchor = math.nan

    def __repr__(self) -> str:
        return f"GraspLineY(axis={self.axis!r}, k_y={self.k_y:g} N/m)"
