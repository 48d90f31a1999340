"""Capabilities a rig adapter provides, as runtime-checkable protocols.

The loop depends on these only; it never imports the simulator. A real rig, the simulated
rig and the replay adapter all implement the same signatures (ophyd-async style).
Positions are in metres, forces in newtons, signals in volts, time in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

__all__ = [
    "ACTUATORS",
    "Clock",
    "Console",
    "Haptic",
    "Reading",
    "Rig",
    "Setup",
]

ACTUATORS = ("motorized", "piezotube", "nanostage")
"""Actuators the supervisor commands (the manual stage is set by hand)."""


@dataclass(slots=True)
class Reading:
    """One sample of everything the rig measures.

    ``amplitude_*`` are demodulated oscillation amplitudes and ``deflection_*`` static
    deflections of photodiodes I and II, in volts (Eq. 1 and 2 convert them). Readbacks exist
    only for closed-loop stages; the piezotube has none.
    """

    t: float = 0.0
    amplitude_I: float = 0.0
    amplitude_II: float = 0.0
    deflection_I: float = 0.0
    deflection_II: float = 0.0
    nanostage: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    motorized: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@runtime_checkable
class Rig(Protocol):
    """Measurements in, set-points out."""

    def read(self) -> Reading:
        """Return the latest sample (may reuse one object between calls)."""
        ...

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        """Send an absolute set-point (m) to one of ``ACTUATORS``."""
        ...

    def stop(self) -> None:
        """Hold every actuator where it is."""
        ...


@runtime_checkable
class Haptic(Protocol):
    """The haptic interface: handle position out, force in."""

    def position(self) -> tuple[float, float, float]:
        """Handle position in the device frame, m."""
        ...

    def apply_force(self, fx: float, fy: float, fz: float) -> None:
        """Force rendered on the handle, N (already clamped by the supervisor)."""
        ...


@runtime_checkable
class Console(Protocol):
    """What the operator sees on screen and the commands they give."""

    def show(self, state: str, prompt: str, display=None) -> None:
        """Display the current phase and what the operator is asked to do; ``display`` is
        the supervisor's screen (``dualtip.supervisor.machine.screen.Screen``: live force,
        driven point, the scene estimate of the task's sphere and its resolved target)."""
        ...

    def poll(self) -> str | None:
        """Return a pending operator command (``confirm``, ``abort`` …) or None."""
        ...


@runtime_checkable
class Clock(Protocol):
    """Time source of the loop: virtual on the simulated rig, wall clock on hardware."""

    realtime: bool

    def now(self) -> float:
        """Current time, s."""
        ...

    def wait_until(self, t: float) -> None:
        """Return once time ``t`` (s) is reached."""
        ...


@dataclass(slots=True)
class Setup:
    """What a rig adapter hands the supervisor: the devices and the clock.

    ``truth`` is for the run summary and benchmarks only (a simulator's ground truth of
    sphere positions); the loop and the couplings never read it. ``duration`` (s) bounds
    a run whose data ends (a replay).
    """

    rig: Rig
    haptic: Haptic
    console: Console
    clock: Clock
    truth: object | None = None
    duration: float | None = None
