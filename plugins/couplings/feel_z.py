"""Eq. 9 — feeling the nanoscale interactions while picking and placing (z axis)."""

from __future__ import annotations

__all__ = ["FeelZ"]


class FeelZ:
    """``F_hz = α_f (F_ao − F0)`` (N): the summed tip force with the grip offset removed.

    ``F_ao`` is ``signals.force`` (F_I + F_II, Eq. 8, N) and ``F0`` is
    ``signals.grip_offset`` (N, recorded at grasp). Adhesion pulling the sphere down bends
    the tips down (``F_ao < F0``): the handle is pulled down (attractive). A lost sphere
    lets both forces return to 0, so the feedback turns positive. Null until ``F0`` exists.
    """

    __slots__ = ("alpha_f", "axis")

    def __init__(self, params, axis: str):
        self.axis = axis
        self.alpha_f = params.alpha_f_feel

    def __call__(self, signals, dt: float) -> float:
        offset = signals.grip_offset
        if offset != offset:
            return 0.0
        return self.alpha_f * (signals.force - offset)

    def reset(self) -> None:
        """Stateless: nothing to forget."""

    def __repr__(self) -> str:
        return f"FeelZ(axis={self.axis!r}, alpha_f={self.alpha_f:g})"
