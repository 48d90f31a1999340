"""The simulated tapping-mode amplitude: how much a tip still oscillates near a surface.

A tip whose apex is ``g`` (m) from the nearest surface (negative: pressed into it) oscillates
with the amplitude ``A(g)`` (SPEC §4): the free amplitude ``A0`` when its taps cannot reach
anything, falling smoothly as it nears the surface (intermittent contact), the touch
amplitude ``A_t`` exactly at touch (``g = 0``: full contact), and towards a residual ``A_r``
as it presses on. The curve is the simulator's, not an estimator's: it is a soft maximum of
the residual and the gap (a softplus knee of width ``bend``), faded into ``A0`` by a
polynomial soft minimum of width ``onset``::

    u(g) = A_r + L·ln(1 + exp((g − g_k)/L)),   g_k chosen so that u(0) = A_t
    A(g) = min(A0, u) − h²·w/4,               h = max(w − |A0 − u|, 0)/w

with ``L = bend`` and ``w = onset``. ``u`` tends to the residual pressed hard and to the
straight line ``g + A_r − g_k`` far out (``bend`` = 130 nm puts it within 1 nm of the gap
itself, so the substrate detection still reads heights); ``A`` is ``A0`` exactly once
``u ≥ A0 + w`` (a tip ``h0`` above the glass is free). ``A`` is continuous with its slope,
and increases strictly with ``g`` until it reaches ``A0``.
"""

from __future__ import annotations

import math

__all__ = ["AmplitudeCurve"]


class AmplitudeCurve:
    """``A(g)`` (m) of the module's docstring; ``tapping`` is ``SimConfig.tapping``."""

    __slots__ = ("_bend", "_beyond", "_free", "_knee", "_onset", "_residual")

    def __init__(self, tapping):
        self._free = tapping.free_amplitude
        self._residual = tapping.residual
        self._bend = tapping.bend
        self._onset = tapping.onset
        rise = (tapping.touch_amplitude - tapping.residual) / tapping.bend
        self._knee = -tapping.bend * math.log(math.expm1(rise))
        self._beyond = self._knee + (self._free - self._residual) + 2.0 * self._onset
        """m: a gap from which ``A`` is ``A0`` exactly, found without the logarithms: there
        ``u ≥ A_r + g − g_k ≥ A0 + 2w`` (the softplus lies above its asymptote), so the
        formula's soft minimum returns ``A0``; the margin ``w`` dwarfs any rounding."""

    def __call__(self, gap: float) -> float:
        if gap >= self._beyond:
            return self._free
        x = (gap - self._knee) / self._bend
        u = self._residual + self._bend * (x + math.log1p(math.exp(-x)) if x > 0.0
                                           else math.log1p(math.exp(x)))
        free, onset = self._free, self._onset
        h = onset - abs(free - u)
        if h <= 0.0:
            return min(free, u)
        h /= onset
        return min(free, u) - h * h * onset / 4.0

    def __repr__(self) -> str:
        return (f"AmplitudeCurve(A0={self._free:g} m, residual={self._residual:g} m, "
                f"bend={self._bend:g} m, onset={self._onset:g} m, knee={self._knee:g} m)")
