"""The simulated 3-DoF haptic handle: a damped mass inside a bounded workspace."""

from __future__ import annotations

__all__ = ["SimHandle"]


class SimHandle:
    """Implements ``dualtip.supervisor.rig.Haptic``.

    ``mass`` (kg) and ``damping`` (N·s/m) are the device's; ``workspace`` is the half-range
    per axis (m); ``force_limit`` (N) is the device's own saturation. The hand's force is
    given to ``step``; the supervisor's force arrives through ``apply_force``.
    """

    __slots__ = ("_damping", "_limit", "_mass", "_workspace", "force", "p", "v")

    def __init__(self, *, mass: float, damping: float, workspace, force_limit: float):
        self._mass, self._damping = mass, damping
        self._workspace = tuple(workspace)
        self._limit = force_limit
        self.p = [0.0, 0.0, 0.0]
        self.v = [0.0, 0.0, 0.0]
        self.force = [0.0, 0.0, 0.0]

    def position(self) -> tuple[float, float, float]:
        p = self.p
        return p[0], p[1], p[2]

    def apply_force(self, fx: float, fy: float, fz: float) -> None:
        limit, force = self._limit, self.force
        low = -limit  # min(max(f, low), limit) without the calls (NaN passes as there)
        fx = low if low > fx else fx
        fy = low if low > fy else fy
        fz = low if low > fz else fz
        force[0] = limit if limit < fx else fx
        force[1] = limit if limit < fy else fy
        force[2] = limit if limit < fz else fz

    def rendered_force(self) -> tuple[float, float, float]:
        """The force the device renders (its own saturation applied), N
        (``dualtip.supervisor.rig.ForceReadback``)."""
        f = self.force
        return f[0], f[1], f[2]

    def step(self, dt: float, hand) -> None:
        """Integrate one step (semi-implicit Euler) under the hand's force ``hand`` (N).

        The state stays plain floats even when the hand's force is NumPy scalars, so the
        supervisor's per-tick arithmetic on ``position()`` is float arithmetic.
        """
        force, damping, mass, workspace = self.force, self._damping, self._mass, self._workspace
        position, velocity = self.p, self.v
        for axis in (0, 1, 2):
            v = velocity[axis]
            v += (float(hand[axis]) + force[axis] - damping * v) / mass * dt
            p = position[axis] + v * dt
            bound = workspace[axis]
            if p > bound or p < -bound:
                p, v = min(max(p, -bound), bound), 0.0
            position[axis], velocity[axis] = p, v
