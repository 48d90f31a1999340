"""The x feedback of pushing: Eq. 3's amplitude repulsion without its contact spring."""

from __future__ import annotations

__all__ = ["PushX"]


class PushX:
    """``F_x = −approach · α_a (A0 − A)`` (N): the contact felt while rolling a sphere.

    While a sphere is pushed it rolls ahead of the tip, so the tip never presses into it:
    Eq. 3's spring ``k_x (x − x_CP)`` would grow with the distance pushed, not with any
    indentation, and is left out. What remains is Eq. 3's repulsion, which saturates at
    ``α_a (A0 − A_residual)`` (≈ 1.1 N) while the tip stays in contact: the operator feels
    the sphere ahead and feels it go (the force falls to zero) when the tip backs off or the
    sphere escapes sideways. ``A = signals.amplitude``, ``A0 = signals.free_amplitude`` (m);
    a missing ``A0`` (nan) gives no force.
    """

    __slots__ = ("alpha_a", "axis")

    def __init__(self, params, axis: str):
        self.axis = axis
        self.alpha_a = params.alpha_a

    def __call__(self, signals, dt: float) -> float:
        free = signals.free_amplitude
        if free != free:  # nan: no free amplitude measured yet
            return 0.0
        return -signals.approach * self.alpha_a * (free - signals.amplitude)

    def reset(self) -> None:
        """Nothing latched."""

    def __repr__(self) -> str:
        return f"PushX(axis={self.axis!r}, alpha_a={self.alpha_a:g} N/m)"
