"""Detector ``surface``: the substrate under a lowered tip, from its tapping amplitude.

A detector is built when its leaf is entered (``factory(spec, run)``) and called as
``detector(reading, signals)``; it returns an event name or None. The machine is
triggered only when one fires.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["surface"]


def surface(spec: LeafSpec, run: RunContext):
    """Fires ``surface`` when the tip presses the substrate: its static force has risen
    ``alignment.touch_force`` above the free reading of its approach (``lower``).

    The amplitude is not used: how it falls with the gap is what the approach measures.
    Needs a few consecutive samples above the threshold so that one noisy sample (1 nN rms
    against a 0.3 µN press) cannot fire it.
    """
    press = run.config.alignment.touch_force
    approaches = run.task.approaches
    above = [0]

    def check(reading: Reading, sig: Signals) -> str | None:
        approach = approaches.get(spec.tip)
        if approach is None:
            return None
        above[0] = above[0] + 1 if sig.force - approach.free_force >= press else 0
        return "surface" if above[0] >= 3 else None

    return check
