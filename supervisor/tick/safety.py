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

from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.rig import ACTUATORS
from dualtip.supervisor.tick.context import Command

__all__ = ["HARD_FORCE_LIMIT", "Safety"]

HARD_FORCE_LIMIT = 3.0
"""N per axis: the limit no configuration can raise (SPEC §3)."""

_AXES = "xyz"
_FORCE_KINDS = ("force_x", "force_y", "force_z")


def _real(value: object) -> float:
    """``value`` as a float, or NaN when it is not a real number (NaN is then refused)."""
    if type(value) is float:
        return value
    if isinstance(value, (float, Real)):  # float first: numpy.float64 skips the ABC check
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

    __slots__ = ("_bounds", "_kinds", "_limit", "_limits", "_steps", "clamps", "reports")

    def __init__(self, config: RigConfig):
        self._limit = min(config.safety.force_limit, config.haptic.force_limit, HARD_FORCE_LIMIT)
        stages = config.stages
        self._bounds = {
            name: tuple(t / 2.0 for t in getattr(stages, name).travel) for name in ACTUATORS
        }
        self._steps = {name: getattr(stages, name).max_step for name in self._bounds}
        self._kinds = {name: (f"{name}_travel", f"{name}_step") for name in self._bounds}
        self._limits = {name: (*self._bounds[name], self._steps[name]) for name in self._bounds}
        """Per actuator: the travel's half-ranges in x, y, z and the step per tick (m), what
        ``apply`` checks the usual tick against in one expression."""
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
        force, limit = cmd.force, self._limit
        fx, fy, fz = force[0], force[1], force[2]
        # the usual tick: three finite floats within the limit (NaN fails), nothing to clamp
        if not (type(fx) is float and type(fy) is float and type(fz) is float
                and -limit <= fx <= limit and -limit <= fy <= limit and -limit <= fz <= limit):
            self._clamp_force(force)
        actuator = cmd.actuator
        if actuator is None:
            return False
        limits = self._limits.get(actuator)
        if limits is None:
            cmd.actuator = None
            self._report("unknown_actuator", "set-point for unknown actuator {!r}: refused",
                         actuator)
            return False
        previous = last[actuator]
        px, py, pz = previous[0], previous[1], previous[2]
        if not math.isfinite(px + py + pz):
            cmd.actuator = None
            self._report(f"{actuator}_unknown", "{} last set-point not finite: refused", actuator)
            return False
        sp = cmd.setpoint
        x, y, z = sp[0], sp[1], sp[2]
        bx, by, bz, step = limits
        if (type(x) is float and type(y) is float and type(z) is float
                and -bx <= x <= bx and -by <= y <= by and -bz <= z <= bz
                and -step <= x - px <= step and -step <= y - py <= step
                and -step <= z - pz <= step):
            return False  # the usual tick: within travel and step, nothing to clamp
        return self._clamp_setpoint(actuator, sp, previous)

    def _clamp_force(self, force: list) -> None:
        """Zero what is not a finite number, clamp the rest to ±limit (N), per axis."""
        limit = self._limit
        for axis in range(3):
            raw = force[axis]
            f = _real(raw)
            if not math.isfinite(f):
                force[axis] = 0.0
                self._report(f"force_{_AXES[axis]}_invalid", "haptic {} force {} not a finite "
                             "number: zeroed", _AXES[axis], _describe(raw))
                continue
            if not -limit <= f <= limit:
                self._report(_FORCE_KINDS[axis], "haptic {} force {:.3g} N clamped to ±{:g} N",
                             _AXES[axis], f, limit)
                f = math.copysign(limit, f)
            force[axis] = f

    def _clamp_setpoint(self, actuator: str, sp: list, previous: list[float]) -> bool:
        """Hold what is not a finite number, clamp the rest to the travel and the step (m),
        per axis; True when the travel clamped."""
        bounds, step = self._bounds[actuator], self._steps[actuator]
        at_travel = False
        kinds = self._kinds[actuator]
        for axis in range(3):
            raw, bound = sp[axis], bounds[axis]
            value = _real(raw)
            if not math.isfinite(value):
                sp[axis] = previous[axis]
                self._report(f"{actuator}_nan", "{} {} set-point {} not a finite number: held",
                             actuator, _AXES[axis], _describe(raw))
                continue
            if not -bound <= value <= bound:
                at_travel = True
                self._report(kinds[0], "{} {} set-point {:.3f} µm outside travel ±{:g} µm: "
                             "clamped", actuator, _AXES[axis], value * 1e6, bound * 1e6)
                value = min(max(value, -bound), bound)
            delta = value - previous[axis]
            if not -step <= delta <= step:
                self._report(kinds[1], "{} {} step {:.1f} nm exceeds {:g} nm per tick: limited",
                             actuator, _AXES[axis], delta * 1e9, step * 1e9)
                value = min(max(previous[axis] + math.copysign(step, delta), -bound), bound)
            sp[axis] = value
        return at_travel

    def _report(self, kind: str, template: str, *values: object) -> None:
        """Count a clamp of ``kind``; its message is formatted only the first time (a clamp
        may repeat every tick while the operator holds the handle against a limit)."""
        self.clamps[kind] += 1
        if kind not in self.reports:
            self.reports[kind] = template.format(*values)
