"""Eq. 10 — assistive feedback while picking and placing (z axis)."""

from __future__ import annotations

__all__ = ["AssistZ"]


class AssistZ:
    """Repulsive help to lift, then a spring holding the sphere at ``z_D`` (N).

    ``F_hz = −α_f (F_ao − F0)`` while ``z < z_PO`` (or before the pull-off is latched), and
    ``F_hz = −α_f (F_ao − F0) − k_z (z − z_PO)`` above it: a restoring spring that balances
    the residual repulsion at ``z_D = z_PO + residual/k_z`` (SPEC §3 explains why the spring
    restores). ``z`` is ``signals.tip_z`` (m, sphere height above its pick-up height),
    ``z_PO`` ``signals.pull_off_height`` (m, nan until latched), ``F_ao`` ``signals.force``
    and ``F0`` ``signals.grip_offset`` (N). ``k_z`` is ``signals.transport_stiffness`` once
    the pull-off has set it for the task's transport height, else the parameters' (N/m).
    Positive is up (repulsive).
    """

    __slots__ = ("alpha_f", "axis", "k_z")

    def __init__(self, params, axis: str):
        self.axis = axis
        self.alpha_f = params.alpha_f_assist
        self.k_z = params.k_z

    def __call__(self, signals, dt: float) -> float:
        offset = signals.grip_offset
        if offset != offset:
            return 0.0
        force = -self.alpha_f * (signals.force - offset)
        above = signals.tip_z - signals.pull_off_height
        if above > 0.0:
            k_z = signals.transport_stiffness
            force -= (self.k_z if k_z != k_z else k_z) * above
        return force

    def reset(self) -> None:
        """Stateless: ``z_PO`` lives in the signals."""

    def __repr__(self) -> str:
        return f"AssistZ(axis={self.axis!r}, alpha_f={self.alpha_f:g}, k_z={self.k_z:g})"
