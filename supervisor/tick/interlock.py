"""Measurement interlocks: what must be true of a sample before any coupling may read it.

Checked by the loop every tick, before the phase runs; a failed check names the cause and
the loop faults instead of running the phase, so a bad sample never reaches a coupling:

- no device reports a fault (``Reading.fault``, set by a hardware adapter: a stage's
  controller error, a DAQ read that timed out …);
- every value of the reading (photodiode volts, stage readbacks, its time stamp) and the
  haptic handle's position is a finite number;
- the sample is fresh: its time stamp ``Reading.t`` advanced within ``safety.stale_after``
  (s) of the loop's clock;
- the measured normal force on each tip stays within ``safety.max_tip_force`` (N);
- no tip's amplitude exceeds its latched free amplitude ``A0`` by more than
  ``safety.amplitude_excess`` (m): a tapping amplitude cannot grow above A0, so such a
  reading is a drifting or broken signal.
"""

from __future__ import annotations

import math

from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["Interlock"]

_CHANNELS = ("amplitude_I", "amplitude_II", "deflection_I", "deflection_II")
_TIPS = (("I", "force_I"), ("II", "force_II"))


class Interlock:
    """Per-tick checks of a run's measurements; each returns a reason or None."""

    __slots__ = ("_excess", "_fresh_at", "_last_t", "_max_force", "_run", "_stale_after")

    def __init__(self, run: RunContext):
        safety = run.config.safety
        self._run = run
        self._stale_after = safety.stale_after
        self._max_force = safety.max_tip_force
        self._excess = safety.amplitude_excess
        self._last_t = -math.inf
        self._fresh_at = 0.0

    def reading_fault(self, reading: Reading, now: float) -> str | None:
        """Why ``reading`` (taken at loop time ``now``, s) must not be used, or None."""
        reason = self.unsound(reading)
        if reason is not None:
            return reason
        t = reading.t
        if t > self._last_t:
            self._last_t, self._fresh_at = t, now
        elif now - self._fresh_at > self._stale_after:
            return (f"measurement stale: no new sample for {(now - self._fresh_at) * 1e3:.0f} ms "
                    f"(limit {self._stale_after * 1e3:g} ms, last sample t = {t:.3f} s)")
        return None

    @staticmethod
    def unsound(reading: Reading) -> str | None:
        """Why ``reading`` must not be used whenever it was taken (a device's fault, a value
        missing or not finite), or None; ``reading_fault`` adds its freshness."""
        if reading.fault is not None:
            return reading.fault
        try:
            n, m = reading.nanostage, reading.motorized
            total = (reading.t + reading.amplitude_I + reading.amplitude_II
                     + reading.deflection_I + reading.deflection_II
                     + n[0] + n[1] + n[2] + m[0] + m[1] + m[2])
        except (TypeError, IndexError):
            return "measurement malformed (a value is not a number)"
        return None if math.isfinite(total) else Interlock._not_finite(reading)

    @staticmethod
    def handle_fault(handle) -> str | None:
        """Why the haptic handle position (m) must not be used, or None."""
        try:
            total = handle[0] + handle[1] + handle[2]
        except (TypeError, IndexError):
            return "haptic handle position malformed"
        return None if math.isfinite(total) else "haptic handle position not finite"

    def signal_fault(self, sig: Signals) -> str | None:
        """Why the converted signals are implausible (force or amplitude limit), or None."""
        limit = self._max_force
        if not (-limit <= sig.force_I <= limit and -limit <= sig.force_II <= limit):
            return self._force_fault(sig)
        run = self._run
        free = run.tasks[run.current].free_amplitude  # ``run.task``, without its call
        if free:
            excess = self._excess
            a0 = free.get("I")
            if a0 is not None and sig.amplitude_I > a0 + excess:
                return self._amplitude_fault("I", sig.amplitude_I, a0)
            a0 = free.get("II")
            if a0 is not None and sig.amplitude_II > a0 + excess:
                return self._amplitude_fault("II", sig.amplitude_II, a0)
        return None

    def _amplitude_fault(self, tip: str, amplitude: float, a0: float) -> str:
        return (f"amplitude of Tip {tip} {amplitude * 1e9:.0f} nm exceeds its free amplitude "
                f"{a0 * 1e9:.0f} nm by more than {self._excess * 1e9:g} nm (amplitude drift)")

    def _force_fault(self, sig: Signals) -> str:
        limit = self._max_force
        for tip, force in _TIPS:
            value = getattr(sig, force)
            if not -limit <= value <= limit:
                return (f"force on Tip {tip} {value * 1e6:.3g} µN beyond the "
                        f"±{limit * 1e6:g} µN limit (force spike)")
        return "tip force beyond limit"

    @staticmethod
    def _not_finite(reading: Reading) -> str:
        t = reading.t
        when = f" at t = {t:.3f} s" if math.isfinite(t) else ""
        for name in _CHANNELS:
            value = getattr(reading, name)
            if not math.isfinite(value):
                diode = "I" if name.endswith("_I") else "II"
                return (f"photodiode {diode} {name.split('_')[0]} not finite ({value}){when}: "
                        "photodiode dropout")
        for stage in ("nanostage", "motorized"):
            if not all(math.isfinite(v) for v in getattr(reading, stage)):
                return f"{stage} readback not finite{when}"
        if not math.isfinite(t):
            return "measurement time stamp not finite"
        return f"measurement out of range{when}"
