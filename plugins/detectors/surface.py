"""Event sources: small callables checked every tick that name an event when they fire.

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
    """Fires ``surface`` when the amplitude drops ``detect_drop`` below the tip's A0.

    Needs a few consecutive samples below the threshold so that one noisy sample
    (2 nm rms against a 40 nm drop) cannot fire it.
    """
    drop = run.config.alignment.detect_drop
    task = run.task
    below = [0]

    def check(reading: Reading, sig: Signals) -> str | None:
        free = task.free_amplitude.get(spec.tip)
        if free is None:
            return None
        below[0] = below[0] + 1 if sig.amplitude < free - drop else 0
        return "surface" if below[0] >= 3 else None

    return check
