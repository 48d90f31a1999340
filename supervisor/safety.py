"""Safety limits applied after every coupling, whatever a plugin returned.

Haptic force: within ±limit per axis (the configured limit, never above 3 N). Set-points:
within the stage's travel (±travel/2 about its centre) and within the stage's maximum step
per tick from the last set-point written. A value that is not a finite real number (NaN,
±inf, ``None``, a string, a complex number, an array …) is replaced by the safe one: zero
force, the last set-point. A command for an actuator the stage table lacks, or from a
last set-point that is not finite, is refused (nothing is moved). Every clamp is counted
and its first occurrence reported.
"""

from __future__ import annotations

import math
from collections import Counter
from numbers import Real

from .config import RigConfig
from .context import Command
from .rig import ACTUATORS

__all__ = ["HARD_FORCE_LIMIT", "Safety"]

HARD_FORCE_LIMIT = 3.0
"""N per axis: the limit no configuration can raise (SPEC §3)."""

_AXES = "xyz"


def _real(value: object) -> float:
    """``value`` as a float, or NaN when it is not a real number (NaN is then refused)."""
    if type(value) is float:
        return value
    if isinstance(value, Real):
        try:
            return float(value)
        except (TypeError, ValueError, OverflowError):
            return math.nan
    return math.nan


def _describe(value: object) -> str:
    """A short, safe description of a refused value (a plugin's object may not print)."""
    return repr(value) if type(value) is float else f"of type {type(value).__name__}"


class Safety:
    """Clamps a ``Command`` in place; ``reports`` holds one message per kind of clamp."""

    __slots__ = ("_bounds", "_limit", "_steps", "clamps", "reports")

    def __init__(self, config: RigConfig):
        self._limit = min(config.safety.force_limit, config.haptic.force_limit, HARD_FORCE_LIMIT)
        stages = config.stages
        self._bounds = {
            name: tuple(t / 2.0 for t in getattr(stages, name).travel) for name in ACTUATORS
        }
        self._steps = {name: getattr(stages, name).max_step for name in self._bounds}
        self.clamps: Counter[str] = Counter()
        self.reports: dict[str, str] = {}

    @property
    def force_limit(self) -> float:
        return self._limit

    def apply(self, cmd: Command, last: dict[str, list[float]]) -> bool:
        """Clamp ``cmd`` against the limits; ``last`` holds the set-points written so far.

        Returns True when a set-point had to be clamped to the stage's travel (an
        automation that runs into its travel cannot finish: the loop faults on it).
        """
        self._clamp_force(cmd.force)
        actuator = cmd.actuator
        if actuator is None:
            return False
        if actuator not in self._bounds:
            cmd.actuator = None
            self._report("unknown_actuator", f"set-point for unknown actuator {actuator!r}: "
                         "refused")
            return False
        previous = last[actuator]
        if not math.isfinite(previous[0] + previous[1] + previous[2]):
            cmd.actuator = None
            self._report(f"{actuator}_unknown", f"{actuator} last set-point not finite: refused")
            return False
        return self._clamp_setpoint(actuator, cmd.setpoint, previous)

    def _clamp_force(self, force: list) -> None:
        limit = self._limit
        for axis in range(3):
            raw = force[axis]
            f = _real(raw)
            if not math.isfinite(f):
                force[axis] = 0.0
                self._report(f"force_{_AXES[axis]}_invalid",
                             f"haptic {_AXES[axis]} force {_describe(raw)} not a finite number: "
                             "zeroed")
                continue
            if not -limit <= f <= limit:
                self._report(f"force_{_AXES[axis]}",
                             f"haptic {_AXES[axis]} force {f:.3g} N clamped to ±{limit:g} N")
                f = math.copysign(limit, f)
            force[axis] = f

    def _clamp_setpoint(self, actuator: str, sp: list, previous: list[float]) -> bool:
        bounds, step = self._bounds[actuator], self._steps[actuator]
        at_travel = False
        for axis in range(3):
            raw, bound = sp[axis], bounds[axis]
            value = _real(raw)
            if not math.isfinite(value):
                sp[axis] = previous[axis]
                self._report(f"{actuator}_nan", f"{actuator} {_AXES[axis]} set-point "
                             f"{_describe(raw)} not a finite number: held")
                continue
            if not -bound <= value <= bound:
                at_travel = True
                self._report(f"{actuator}_travel",
                             f"{actuator} {_AXES[axis]} set-point {value * 1e6:.3f} µm outside "
                             f"travel ±{bound * 1e6:g} µm: clamped")
                value = min(max(value, -bound), bound)
            delta = value - previous[axis]
            if not -step <= delta <= step:
                self._report(f"{actuator}_step",
                             f"{actuator} {_AXES[axis]} step {delta * 1e9:.1f} nm exceeds "
                             f"{step * 1e9:g} nm per tick: limited")
                value = min(max(previous[axis] + math.copysign(step, delta), -bound), bound)
            sp[axis] = value
        return at_travel

    def _report(self, kind: str, message: str) -> None:
        self.clamps[kind] += 1
        self.reports.setdefault(kind, message)
