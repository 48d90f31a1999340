"""A viscous coupling: the handle resists the driven point's motion on one axis.

    F = −c · v,   v = low-passed d(tip)/dt on the coupling's axis (sample frame, m/s)

With ``c = 5e4 N·s/m`` a tip moving at 2 µm/s (the automatic substrate search) is felt as
0.1 N. The velocity is differentiated from ``signals.tip_<axis>`` and smoothed by a
first-order low-pass of time constant ``tau`` (s) so readback noise (≈ 0.1 nm a tick) is
not felt as buzz. The tip moves with the handle (the supervisor maps the nanostage with
gain −α_d and the piezotube with +α_d), so the force opposes the hand.
"""

from __future__ import annotations

import math

__all__ = ["Viscous"]


class Viscous:
    """Viscous damping on ``axis``: ``coupling(signals, dt) -> force`` (N)."""

    __slots__ = ("_field", "_last", "_velocity", "axis", "damping", "tau")

    def __init__(self, params, axis: str, *, damping: float = 5e4, tau: float = 0.02):
        self.axis, self.damping, self.tau = axis, damping, tau
        self._field = f"tip_{axis}"
        self._last = math.nan
        self._velocity = 0.0

    def __call__(self, signals, dt: float) -> float:
        position = getattr(signals, self._field)
        last, self._last = self._last, position
        if math.isnan(last):
            return 0.0
        blend = dt / (self.tau + dt)
        self._velocity += blend * ((position - last) / dt - self._velocity)
        return -self.damping * self._velocity

    def reset(self) -> None:
        """Forget the last position and the velocity (on entering a phase)."""
        self._last = math.nan
        self._velocity = 0.0

    def __repr__(self) -> str:
        return f"Viscous(axis={self.axis!r}, damping={self.damping:g} N·s/m, tau={self.tau:g} s)"
