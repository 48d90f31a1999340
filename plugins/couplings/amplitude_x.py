"""Eq. 3: the x feedback of tip alignment, from the tapping amplitude (tapping mode)."""

from __future__ import annotations

import math

__all__ = ["CONTACT_FILTER", "AmplitudeX"]

CONTACT_FILTER = 5e-3
"""s: time constant of the amplitude the contact spring's latch reads (a first-order low
pass): at 1 kHz it averages the noise to ≈ 1/3 and lags the approach by 5 ms (≈ 5 nm at an
alignment's 1 µm/s)."""


class AmplitudeX:
    """Repulsion growing as the tip nears the object, then a contact spring (Eq. 3, N).

    Sign convention (like Eq. 10's note in SPEC §3): the printed law gives the magnitude of
    the repulsion along the tip's approach direction ``approach = signals.approach`` (+1 for
    Tip I, which approaches towards +x; −1 for Tip II); the force on the handle points
    against the approach::

        F_x = −approach · [α_a (A0 − A) + s · k_x · approach · (x − x_CP)]

    with ``A`` the selected photodiode's amplitude (m), ``A0 = signals.free_amplitude`` (m),
    ``x = signals.tip_x`` (m, sample frame) and ``s = 1`` once ``x_CP`` is latched and while
    the contact amplitude ``Ā ≤ A_CP``, else 0. ``x_CP`` is latched at the first tick where
    ``Ā`` reaches ``A_CP`` (full contact); `reset` forgets it. Null far away (``A = A0``),
    growing on approach (intermittent contact), growing faster (``α_a + k_x`` per metre)
    past ``x_CP``. A missing ``A0`` (nan) gives no force.

    ``Ā`` is ``A`` low-passed with the time constant ``CONTACT_FILTER`` (first order): the
    amplitude noise (2 nm rms a sample) averaged to a third, so a tip whose amplitude only
    grazes ``A_CP`` in free air (a few nm above it) does not latch ``x_CP`` on one low
    sample, and the spring engages at touch, where the amplitude reaches ``A_CP`` (SPEC §4).
    The repulsion ``α_a (A0 − A)`` reads ``A`` itself.
    """

    __slots__ = ("A_CP", "_contact", "alpha_a", "axis", "k_x", "x_CP")

    def __init__(self, params, axis: str):
        self.axis = axis
        self.alpha_a = params.alpha_a
        self.k_x = params.k_x
        self.A_CP = params.A_CP
        self.x_CP = math.nan
        self._contact = math.nan

    def __call__(self, signals, dt: float) -> float:
        amplitude, free = signals.amplitude, signals.free_amplitude
        if free != free:  # nan: no free amplitude measured yet
            return 0.0
        approach = signals.approach
        magnitude = self.alpha_a * (free - amplitude)
        contact = self._contact
        if contact != contact:
            contact = amplitude
        else:
            contact += min(dt / CONTACT_FILTER, 1.0) * (amplitude - contact)
        self._contact = contact
        if contact <= self.A_CP:
            x = signals.tip_x
            if self.x_CP != self.x_CP:
                self.x_CP = x
            magnitude += self.k_x * approach * (x - self.x_CP)
        return -approach * magnitude

    def reset(self) -> None:
        """Forget the latched full-contact position ``x_CP`` and the filtered amplitude."""
        self.x_CP = math.nan
        self._contact = math.nan

    def __repr__(self) -> str:
        return (f"AmplitudeX(axis={self.axis!r}, alpha_a={self.alpha_a:g} N/m, "
                f"k_x={self.k_x:g} N/m, A_CP={self.A_CP:g} m, x_CP={self.x_CP:g} m)")
