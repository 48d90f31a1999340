"""A rig that measures nothing new (``--rig null``): the supervisor's cost alone.

Every sample is the same fixed reading — both tips oscillating freely (amplitude ``A0``
= 0.4 µm, the simulated rig's default), no static deflection (zero force), the closed-loop
stages' readbacks fixed at their centre — stamped with the clock's time so the interlocks
see fresh samples. The handle follows a slow circle in x–y through its centre (radius
0.1 mm, period 5 s: the actuators trace 50 nm at ≈ 0.06 nm per tick at 1 kHz, and a
virtual spring of Eq. 4 stays well inside the force limit) and stays at z = 0; the
console never commands; the clock is virtual (``wait_until`` jumps to the deadline). What
the supervisor sends is counted, never fed back. ``NullRig.sample`` may be edited (volts,
m) to hold a phase whose detectors would fire on free amplitudes and zero forces.
"""

from __future__ import annotations

import math

from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.registry import SetupRequest
from dualtip.supervisor.rig import Reading, Setup

__all__ = ["FREE_AMPLITUDE", "NullClock", "NullConsole", "NullHandle", "NullRig", "make_setup"]

FREE_AMPLITUDE = 0.4e-6
"""m: the tips' fixed oscillation amplitude (free, far from any object)."""
CIRCLE_RADIUS = 0.1e-3
"""m: radius of the handle's circle in x–y."""
CIRCLE_PERIOD = 5.0
"""s: period of the handle's circle."""


class NullClock:
    """Implements ``dualtip.supervisor.rig.Clock``: virtual time that jumps to each deadline (s)."""

    realtime = False

    def __init__(self):
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def wait_until(self, t: float) -> None:
        if t > self.t:
            self.t = t


class NullRig:
    """Implements ``dualtip.supervisor.rig.Rig``: the same ``sample`` every call, stamped with the
    clock's time; set-points are counted (``moves``), not applied."""

    readbacks = frozenset()
    """No readback follows the set-points: they are fixed (``dualtip check`` skips the move
    checks)."""

    def __init__(self, rig: RigConfig, clock: NullClock):
        self._clock = clock
        c = rig.cantilevers
        self.sample = Reading(amplitude_I=FREE_AMPLITUDE / c.I.beta,
                              amplitude_II=FREE_AMPLITUDE / c.II.beta)
        self.moves = 0

    def read(self) -> Reading:
        sample = self.sample
        sample.t = self._clock.t
        return sample

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        self.moves += 1

    def stop(self) -> None:
        """Nothing moves."""


class NullHandle:
    """Implements ``dualtip.supervisor.rig.Haptic``: a hand tracing a slow circle in x–y (m); the
    last force rendered is kept in ``force`` (N)."""

    __slots__ = ("_clock", "_omega", "force")

    def __init__(self, clock: NullClock):
        self._clock = clock
        self._omega = 2.0 * math.pi / CIRCLE_PERIOD
        self.force = [0.0, 0.0, 0.0]

    def position(self) -> tuple[float, float, float]:
        phase = self._omega * self._clock.t
        return CIRCLE_RADIUS * math.sin(phase), CIRCLE_RADIUS * (1.0 - math.cos(phase)), 0.0

    def apply_force(self, fx: float, fy: float, fz: float) -> None:
        force = self.force
        force[0], force[1], force[2] = fx, fy, fz

    def rendered_force(self) -> tuple[float, float, float]:
        """The last force applied, N: an ideal device renders what it is sent."""
        force = self.force
        return force[0], force[1], force[2]


class NullConsole:
    """Implements ``dualtip.supervisor.rig.Console``: nobody watches, nobody commands."""

    def show(self, state: str, prompt: str, display=None) -> None:
        """Nothing is displayed."""

    def poll(self) -> str | None:
        return None


def make_setup(rig: RigConfig, request: SetupRequest) -> Setup:
    """The ``null`` adapter; the request's scene, seed and argument are ignored."""
    clock = NullClock()
    return Setup(rig=NullRig(rig, clock), haptic=NullHandle(clock), console=NullConsole(),
                 clock=clock)
