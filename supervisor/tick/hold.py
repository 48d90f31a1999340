"""The defined hold of the ``fault`` and ``paused`` states.

While holding, no actuator receives a new set-point (each stays at the last one written:
the closed-loop stages servo there, the piezotube keeps its command) and the haptic force
ramps linearly from the force applied on the last tick before the hold to zero over
``safety.fault_ramp`` (s), then stays zero. No coupling, detector or automation runs, so
nothing in the hold reads a measurement.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command
from dualtip.supervisor.tick.offload import ticks_for
from dualtip.supervisor.tick.signals import Signals

__all__ = ["Hold"]


class Hold:
    """The phase the loop runs in ``fault`` and ``paused`` (same interface as ``Phase``)."""

    __slots__ = ("_needed", "_start", "_ticks", "_total", "actuator", "automation", "couplings",
                 "detectors", "name", "photodiode", "spec")

    def __init__(self, name: str, prompt: str, ramp: float):
        self.name = name
        self.spec = LeafSpec(name, prompt)
        self.actuator = self.automation = self.photodiode = None
        self.couplings = self.detectors = ()
        self._total = ramp
        self._start: tuple[float, float, float] | None = None
        self._ticks = 0
        self._needed = 1

    @property
    def settled(self) -> bool:
        """True once the haptic force has reached zero."""
        return self._start is not None and self._ticks >= self._needed

    def latch(self, run, sig: Signals) -> None:
        """Nothing to latch: a hold reads no signal."""

    def step(self, reading: Reading, sig: Signals, handle, cmd: Command, dt: float) -> None:
        """Hold the actuators; the entry force falls to zero in ``ceil(fault_ramp / dt)`` ticks."""
        cmd.actuator = None
        force = cmd.force
        if self._start is None:
            self._start = (force[0], force[1], force[2])
            self._needed = ticks_for(self._total, dt)
        self._ticks += 1
        scale = max(0.0, 1.0 - self._ticks / self._needed)
        start = self._start
        force[0], force[1], force[2] = start[0] * scale, start[1] * scale, start[2] * scale

    def __repr__(self) -> str:
        return f"Hold({self.name!r}, ramp={self._total:g} s, ticks={self._ticks})"

