"""Safety limits applied after every coupling, whatever a plugin returned.

Haptic force: within ±limit per axis (the configured limit, never above 3 N). Set-points:
within the stage's travel (±travel/2 about its centre) and within the stage's maximum step
per tick from the last set-point written. A non-finite value is replaced by the safe one
(zero force, the last set-point). Every clamp is counted and its first occurrence reported.
"""

from __future__ import annotations

import math
from collections import Counter

from .config import RigConfig
from .context import Command

__all__ = ["HARD_FORCE_LIMIT", "Safety"]

HARD_FORCE_LIMIT = 3.0
"""N per axis: the limit no configuration can raise (SPEC §3)."""

_AXES = "xyz"


class Safety:
    """Clamps a ``Command`` in place; ``reports`` holds one message per kind of clamp."""

    __slots__ = ("_bounds", "_limit", "_steps", "clamps", "reports")

    def __init__(self, config: RigConfig):
        self._limit = min(config.safety.force_limit, config.haptic.force_limit, HARD_FORCE_LIMIT)
        stages = config.stages
        self._bounds = {
            name: tuple(t / 2.0 for t in getattr(stages, name).travel)
            for name in ("motorized", "piezotube", "nanostage")
        }
        self._steps = {name: getattr(stages, name).max_step for name in self._bounds}
        self.clamps: Counter[str] = Counter()
        self.reports: dict[str, str] = {}

    @property
    def force_limit(self) -> float:
        return self._limit

    def apply(self, cmd: Command, last: dict[str, list[float]]) -> None:
        """Clamp ``cmd`` against the limits; ``last`` holds the set-points written so far."""
        limit = self._limit
        force = cmd.force
        for axis in range(3):
            f = force[axis]
            if not -limit <= f <= limit:
                force[axis] = 0.0 if math.isnan(f) else math.copysign(limit, f)
                self._report(f"force_{_AXES[axis]}",
                             f"haptic {_AXES[axis]} force {f:.3g} N clamped to ±{limit:g} N")
        actuator = cmd.actuator
        if actuator is None:
            return
        bounds, step, previous = self._bounds[actuator], self._steps[actuator], last[actuator]
        sp = cmd.setpoint
        for axis in range(3):
            value, bound = sp[axis], bounds[axis]
            if not math.isfinite(value):
                sp[axis] = previous[axis]
                self._report(f"{actuator}_nan",
                             f"{actuator} {_AXES[axis]} set-point not finite: held")
                continue
            if not -bound <= value <= bound:
                sp[axis] = min(max(value, -bound), bound)
                self._report(f"{actuator}_travel",
                             f"{actuator} {_AXES[axis]} set-point {value * 1e6:.3f} µm outside "
                             f"travel ±{bound * 1e6:g} µm: clamped")
            delta = sp[axis] - previous[axis]
            if not -step <= delta <= step:
                sp[axis] = previous[axis] + math.copysign(step, delta)
                self._report(f"{actuator}_step",
                             f"{actuator} {_AXES[axis]} step {delta * 1e9:.1f} nm exceeds "
                             f"{step * 1e9:g} nm per tick: limited")

    def _report(self, kind: str, message: str) -> None:
        self.clamps[kind] += 1
        self.reports.setdefault(kind, message)
