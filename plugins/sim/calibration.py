"""The simulated rig's true constants: what ``config/rig.yaml`` calibrates, never exactly.

A rig is calibrated, not known (SPEC §4, §7): each constant the supervisor takes from
rig.yaml is off the simulator's truth by a seeded relative error of σ =
``calibration_spread`` (normal), drawn once per run from its own stream
(``streams.CALIBRATION``):

- ``beta`` (m/V, per tip): the amplitude scale of Eq. 1; the photodiode gives
  ``A / beta`` volts;
- ``sensitivity`` (N/V, per tip): ``k_n·S_n`` of Eq. 2; the photodiode gives
  ``F / sensitivity`` volts. The error is the optical lever's (``S_n``): the cantilevers'
  mechanical stiffness ``stiffness`` (N/m) stays rig.yaml's ``k_n``;
- ``tube_hysteresis``: the piezotube's loop width, about ``sim.yaml``'s ``piezotube``
  (the simulator's own figure, rig.yaml's calibrated one by default);
- ``tube_gain``: metres the piezotube moves per metre commanded, about 1.

With a spread of 0 every constant is its calibrated value exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TrueConstants"]

TIPS = ("I", "II")


@dataclass(frozen=True, slots=True)
class TrueConstants:
    """The simulator's constants (SI); see the module's docstring."""

    beta: dict[str, float]
    sensitivity: dict[str, float]
    stiffness: dict[str, float]
    tube_hysteresis: float
    tube_gain: float

    @classmethod
    def draw(cls, rig, sim, rng: np.random.Generator) -> TrueConstants:
        """Constants about ``rig`` (``RigConfig``) and ``sim`` (``SimConfig``) with relative
        errors of σ = ``sim.calibration_spread`` drawn from ``rng``."""
        spread = sim.calibration_spread
        e = [1.0 + spread * float(v) for v in rng.normal(0.0, 1.0, 6)]
        cantilevers = {"I": rig.cantilevers.I, "II": rig.cantilevers.II}
        return cls(
            beta={tip: cantilevers[tip].beta * e[k] for k, tip in enumerate(TIPS)},
            sensitivity={tip: cantilevers[tip].k_n * cantilevers[tip].S_n * e[2 + k]
                         for k, tip in enumerate(TIPS)},
            stiffness={tip: cantilevers[tip].k_n for tip in TIPS},
            tube_hysteresis=sim.piezotube.hysteresis * e[4],
            tube_gain=e[5],
        )
