"""Capabilities a rig adapter provides, as runtime-checkable protocols.

The loop depends on these only; it never imports the simulator. A real rig, the simulated
rig and the replay adapter all implement the same signatures (ophyd-async style).
Positions are in metres, forces in newtons, signals in volts, time in seconds.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:
    from dualtip.supervisor.tick.signals import Signals

__all__ = [
    "ACTUATORS",
    "ROLES",
    "Clock",
    "Console",
    "Evaluator",
    "ForceReadback",
    "Haptic",
    "Parts",
    "Reading",
    "Rig",
    "Setup",
    "split_built",
]

ACTUATORS = ("motorized", "piezotube", "nanostage")
"""Actuators the supervisor commands (the manual stage is set by hand)."""

ROLES = ("haptic", "photodiodes", "nanostage", "motorized", "piezotube", "console", "clock")
"""What the devices of a rig serve: the handle, the photodiodes' channels of ``Reading``,
each commanded actuator (with its readback where it has one), the operator's console and the
loop's clock. A ``Setup`` serves every role; a device adapter's ``Parts`` some of them."""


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
    fault: str | None = None
    """Why a device cannot be trusted any more (a stage's controller error, a DAQ read that
    timed out …), set by a hardware adapter; the interlocks fault on it before any coupling
    runs. None while every device is healthy."""


@runtime_checkable
class Rig(Protocol):
    """Measurements in, set-points out.

    The loop calls ``read`` once a tick, then ``move`` for the actuator the phase drives (if
    any), and ``stop`` once when the run ends. Nothing else is called.
    """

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
    """The haptic interface: handle position out, force in.

    The loop calls ``position`` and then ``apply_force`` once a tick, and
    ``apply_force(0, 0, 0)`` when the run ends.
    """

    def position(self) -> tuple[float, float, float]:
        """Handle position in the device frame, m."""
        ...

    def apply_force(self, fx: float, fy: float, fz: float) -> None:
        """Force rendered on the handle, N (already clamped by the supervisor)."""
        ...


@runtime_checkable
class ForceReadback(Protocol):
    """Optional: a haptic device that reports the force it renders (``dualtip check``)."""

    def rendered_force(self) -> tuple[float, float, float]:
        """Force the device renders on the handle now, N, in the handle's frame."""
        ...


@runtime_checkable
class Console(Protocol):
    """What the operator sees on screen and the commands they give.

    The machine calls ``show`` on entering every state and when an automatic step waits for
    the operator's ``confirm``; the loop calls ``poll`` once a tick.
    """

    def show(self, state: str, prompt: str, display: Signals) -> None:
        """Display the current state and what the operator is asked to do.

        ``display`` is the supervisor's screen (``dualtip.supervisor.machine.screen.Screen``:
        the live signals, the driven point, the scene estimate of the task's sphere and its
        resolved target), updated in place every tick: read it, never write it.
        """
        ...

    def poll(self) -> str | None:
        """Return a pending operator command or None.

        Commands: ``confirm``, ``again``, ``abort``, ``pause``, ``resume``, ``reset``; one the
        current state does not accept is recorded as ``invalid:<command>`` and changes nothing.
        """
        ...


@runtime_checkable
class Clock(Protocol):
    """Time source of the loop: virtual on the simulated rig, wall clock on hardware.

    The loop reads ``realtime`` (a real-time clock's late ticks count as overruns), calls
    ``now`` at least once a tick (the interlocks' staleness check) and ``wait_until`` after
    every tick; a virtual clock advances the world there.
    """

    realtime: bool

    def now(self) -> float:
        """Current time, s."""
        ...

    def wait_until(self, t: float) -> None:
        """Return once time ``t`` (s) is reached."""
        ...


@runtime_checkable
class Evaluator(Protocol):
    """A simulated rig's ground truth, for scoring a run: the run summary and benchmarks.

    A rig adapter that has one returns it beside its ``Setup``, never inside it
    (``dualtip.supervisor.hookspecs.dualtip_rig_adapters``); the loop, the supervisor and the
    operator never see it, and it is not called while the run ticks.
    """

    def report(self, context: Any) -> Mapping[str, Any]:
        """Truth fields of the run summary for one task (``RunContext`` task ``context``):
        e.g. ``final_m``, ``radius_m``, ``error_nm``, ``alignment``."""
        ...


@dataclass(slots=True)
class Setup:
    """What a rig adapter hands the supervisor: the devices and the clock; no truth.

    ``duration`` (s) bounds a run whose data ends (a replay). ``close`` releases the devices
    (real hardware); it is called once the run has ended and the loop has left the rig safe.
    """

    rig: Rig
    haptic: Haptic
    console: Console
    clock: Clock
    duration: float | None = None
    close: Callable[[], None] | None = None


@dataclass(slots=True)
class Parts:
    """What a device adapter hands the composite ``rig`` adapter: the ``roles`` it serves.

    ``rig`` serves the photodiode and actuator roles named (its ``read`` fills those fields of
    the ``Reading``, its ``move`` accepts those actuators); ``haptic``, ``console`` and
    ``clock`` serve their roles. ``realtime`` says a part is real hardware, so the run must
    keep wall-clock time. ``engaged`` is the operator's dead-man (False while nobody holds
    the device: the run is paused, and resumed once it is True again). ``close`` releases
    the devices; the composite calls it once, on every exit path.
    """

    roles: frozenset[str]
    rig: Rig | None = None
    haptic: Haptic | None = None
    console: Console | None = None
    clock: Clock | None = None
    realtime: bool = False
    engaged: Callable[[], bool] | None = None
    close: Callable[[], None] | None = None
    identity: dict[str, str] = field(default_factory=dict)
    """What each device said it is (a controller's ``*IDN?``, the haptic device's name)."""


def split_built(built: Any) -> tuple[Any, Evaluator | None]:
    """A rig adapter factory's result as ``(setup, evaluator)``: a ``Setup`` alone, or the
    pair an adapter with ground truth returns (``hookspecs.dualtip_rig_adapters``)."""
    if isinstance(built, tuple):
        setup, evaluator = built
        return setup, evaluator
    return built, None
