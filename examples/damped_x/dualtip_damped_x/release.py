"""A detector: release the placed sphere automatically once it has settled.

In ``pickplace.F`` (Table III step F) the sphere is on the substrate and the vertical motion
is stopped; the built-in protocol waits for the operator to ``confirm`` the release. This
detector takes that transition itself (the method allows a transition "confirmed by the
operator or taken automatically"): it fires ``confirm`` once the summed force
``F_ao = F_I + F_II`` (``signals.force``, N) has stayed within ``band`` of the value it had
when it last moved for ``hold`` seconds — the sphere rests, nothing is still sliding or
snapping in. With the simulated rig's 1 nN rms per photodiode (≈ 1.4 nN on the sum) a
10 nN band is ≈ 7 σ: noise alone does not restart the wait.
"""

from __future__ import annotations

import math

__all__ = ["auto_release"]

BAND = 10e-9
"""N: how far F_ao may move while the sphere counts as settled."""
HOLD = 0.1
"""s: how long F_ao must stay within the band (well under an operator's reaction)."""


def auto_release(spec, run, *, band: float = BAND, hold: float = HOLD):
    """``factory(spec, run)`` of the ``auto_release`` detector: returns
    ``check(reading, signals) -> "confirm" | None``, called every tick of the leaf."""
    needed = max(1, math.ceil(hold / run.dt - 1e-9))
    reference = [math.nan]
    steady = [0]

    def check(reading, signals) -> str | None:
        force = signals.force
        if not abs(force - reference[0]) <= band:  # also true on the first tick (nan)
            reference[0], steady[0] = force, 0
            return None
        steady[0] += 1
        return "confirm" if steady[0] >= needed else None

    return check
