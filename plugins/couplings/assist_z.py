"""Eq. 10 — assistive feedback while picking and placing (z axis)."""

from __future__ import annotations

import math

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

    **Placing (Table III E–F).** Once the pull-off is latched and the sphere is back below
    ``z_PO`` it is being set down: the feedback only *decreases*, from the residual
    repulsion to null as the substrate takes the sphere back to ``F0``. The repulsion
    ``−α_f (F_ao − F0)`` is then bounded by its least value since the leaf began (an
    envelope that never rises): the snap-in's adhesion, which pulls ``F_ao`` further below
    ``F0`` on touch-down, can no longer turn into an upward push that lifts the sphere off
    again, and a force pressed beyond ``F0`` gives no pull (the envelope stays ≥ 0).
    """

    __slots__ = ("_placing", "alpha_f", "axis", "k_z")

    def __init__(self, params, axis: str):
        self.axis = axis
        self.alpha_f = params.alpha_f_assist
        self.k_z = params.k_z
        self._placing = math.inf

    def __call__(self, signals, dt: float) -> float:
        offset = signals.grip_offset
        if offset != offset:
            return 0.0
        force = -self.alpha_f * (signals.force - offset)
        above = signals.tip_z - signals.pull_off_height
        if above > 0.0:
            k_z = signals.transport_stiffness
            return force - (self.k_z if k_z != k_z else k_z) * above
        if above <= 0.0:  # z_PO latched (not nan) and the sphere below it: placing
            envelope = min(self._placing, max(force, 0.0))
            self._placing = envelope
            return envelope
        return force

    def reset(self) -> None:
        """Forget the placing envelope (``z_PO`` itself lives in the signals)."""
        self._placing = math.inf

    def __repr__(self) -> str:
        return f"AssistZ(axis={self.axis!r}, alpha_f={self.alpha_f:g}, k_z={self.k_z:g})"
