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
        limit = self._limit
        self.force[0] = min(max(fx, -limit), limit)
        self.force[1] = min(max(fy, -limit), limit)
        self.force[2] = min(max(fz, -limit), limit)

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
        for axis in range(3):
            a = (float(hand[axis]) + self.force[axis] - self._damping * self.v[axis]) / self._mass
            v = self.v[axis] + a * dt
            p = self.p[axis] + v * dt
            bound = self._workspace[axis]
            if p > bound or p < -bound:
                p, v = min(max(p, -bound), bound), 0.0
            self.p[axis], self.v[axis] = p, v
