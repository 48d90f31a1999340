"""The per-tick signals the couplings read: plain floats in one slotted object.

The loop fills one ``Signals`` instance in place every tick (no allocation); couplings
read the fields they need. ``nan`` marks a quantity that does not exist yet (no guide,
no pull-off latched).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from operator import attrgetter

from dualtip.supervisor.inputs.rig_config import Cantilevers
from dualtip.supervisor.rig import Reading

__all__ = ["APPROACH", "NAN", "ReadOnlySignals", "Sensing", "Signals"]

NAN = math.nan
APPROACH = {"I": 1.0, "II": -1.0}
"""Tip I approaches objects towards +x, Tip II towards −x (SPEC §1)."""


@dataclass(slots=True)
class Signals:
    """What a coupling may use, SI units.

    ``amplitude`` and ``force`` are the photodiode selected by the current phase (switch S2);
    ``tip_*`` is the driven point (tip or grasped sphere) in the sample frame; ``approach`` is
    +1 when the tip approaches objects towards +x (Tip I) and −1 for Tip II; ``stage_*`` is
    the nanostage readback. ``transport_stiffness`` is the task's ``k_z`` set at the pull-off
    for its transport height (N/m; nan: the coupling's own ``k_z``).
    """

    t: float = 0.0
    amplitude_I: float = NAN
    amplitude_II: float = NAN
    force_I: float = NAN
    force_II: float = NAN
    amplitude: float = NAN
    force: float = NAN
    free_amplitude: float = NAN
    tip_x: float = 0.0
    tip_y: float = 0.0
    tip_z: float = 0.0
    stage_x: float = 0.0
    stage_y: float = 0.0
    stage_z: float = 0.0
    approach: float = 1.0
    grasp_line: float = NAN
    grip_offset: float = NAN
    pull_off_height: float = NAN
    transport_stiffness: float = NAN
    valid: bool = True


class ReadOnlySignals:
    """A read-only view of one ``Signals``: what a coupling is given (issue 16).

    Every field of ``Signals`` reads through (≈ 50 ns a field, no copy per tick); any
    assignment raises ``AttributeError``, which the phase reports as a fault of the
    coupling that tried it.
    """

    __slots__ = ("_signals",)

    def __init__(self, signals: Signals):
        object.__setattr__(self, "_signals", signals)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"signals are read-only for a coupling (it set {name!r})")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"signals are read-only for a coupling (it deleted {name!r})")

    def __repr__(self) -> str:
        return f"ReadOnlySignals({self._signals!r})"


for _field in dataclasses.fields(Signals):
    setattr(ReadOnlySignals, _field.name, property(attrgetter(f"_signals.{_field.name}")))
del _field


class Sensing:
    """Eq. 1 (tapping amplitude) and Eq. 2 (static normal force) from photodiode volts."""

    __slots__ = ("_beta_I", "_beta_II", "_gain_I", "_gain_II")

    def __init__(self, cantilevers: Cantilevers):
        self._beta_I = cantilevers.I.beta
        self._beta_II = cantilevers.II.beta
        self._gain_I = cantilevers.I.k_n * cantilevers.I.S_n
        self._gain_II = cantilevers.II.k_n * cantilevers.II.S_n

    def update(self, reading: Reading, signals: Signals) -> bool:
        """Convert ``reading`` into ``signals``; return False if any value is not finite."""
        signals.t = reading.t
        stage = reading.nanostage
        signals.stage_x, signals.stage_y, signals.stage_z = stage[0], stage[1], stage[2]
        a_I = self._beta_I * reading.amplitude_I
        a_II = self._beta_II * reading.amplitude_II
        f_I = self._gain_I * reading.deflection_I
        f_II = self._gain_II * reading.deflection_II
        valid = math.isfinite(a_I + a_II + f_I + f_II)
        if valid:
            signals.amplitude_I, signals.amplitude_II = a_I, a_II
            signals.force_I, signals.force_II = f_I, f_II
        signals.valid = valid
        return valid
