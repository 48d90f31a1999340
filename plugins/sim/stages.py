"""Simulated positioning stages: what each actuator really does with a set-point.

Plain-float models stepped once per tick. Limits (travel) are enforced by the supervisor;
the stages only model dynamics, resolution and the actuator's imperfections.
"""

from __future__ import annotations

import math

import numpy as np
from dualtip.plugins.sim.streams import BlockNormals

__all__ = ["ClosedLoopStage", "ManualStage", "Piezotube"]


def _quantise(value: float, step: float) -> float:
    return round(value / step) * step


class ClosedLoopStage:
    """A closed-loop stage (nanostage, motorized): first-order settling, noisy readback.

    ``settle_time`` is the ≈ 4 τ time to settle on a step (s); ``resolution`` quantises the
    set-point (m); ``readback_noise`` is the rms noise of the position readback (m).
    """

    __slots__ = ("_noise", "_normals", "_tau", "position", "resolution", "setpoint")

    def __init__(self, start, *, resolution: float, settle_time: float, readback_noise: float,
                 noise: BlockNormals):
        self.position = [float(v) for v in start]
        self.setpoint = list(self.position)
        self.resolution = resolution
        self._tau = settle_time / 4.0
        self._noise = readback_noise
        self._normals = noise

    def command(self, x: float, y: float, z: float) -> None:
        step = self.resolution
        self.setpoint[0] = _quantise(x, step)
        self.setpoint[1] = _quantise(y, step)
        self.setpoint[2] = _quantise(z, step)

    def step(self, dt: float) -> None:
        alpha = 1.0 - math.exp(-dt / self._tau)
        position, setpoint = self.position, self.setpoint
        for axis in range(3):
            position[axis] += alpha * (setpoint[axis] - position[axis])

    def readback(self, out: list[float]) -> None:
        position = self.position
        if self._noise:
            sigma = self._noise
            z = self._normals.take(3)
            out[0] = position[0] + sigma * z[0]
            out[1] = position[1] + sigma * z[1]
            out[2] = position[2] + sigma * z[2]
        else:
            out[0], out[1], out[2] = position[0] + 0.0, position[1] + 0.0, position[2] + 0.0


class Piezotube:
    """Open-loop piezotube: no readback, rate-independent hysteresis and creep.

    Hysteresis is a play operator of half-width ``span/2`` whose output weighs ``width``:
    after a long excursion the tube lags its command by ``width·span/2`` (m), and a
    reversal sweeps the lag across ``±width·span/2`` over one ``span``. The tube moves
    ``gain`` metres per metre of that (its true sensitivity; 1 when the calibration is
    exact). Creep moves the tube at ``drift`` (m/s) in a random direction fixed per run.
    """

    __slots__ = ("_drift", "_gain", "_half", "_play", "_width", "command_xyz", "creep",
                 "frozen", "position")

    def __init__(self, *, width: float, span: float, drift: float, rng: np.random.Generator,
                 gain: float = 1.0):
        self.command_xyz = [0.0, 0.0, 0.0]
        self._play = [0.0, 0.0, 0.0]
        self.position = [0.0, 0.0, 0.0]
        self.creep = [0.0, 0.0, 0.0]
        self._half = span / 2.0
        self._width = width
        self._gain = gain
        self.frozen = False
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        self._drift = [float(v) * drift for v in direction]

    def command(self, x: float, y: float, z: float) -> None:
        if not self.frozen:
            self.command_xyz[0], self.command_xyz[1], self.command_xyz[2] = x, y, z

    def step(self, dt: float) -> None:
        half, width, gain = self._half, self._width, self._gain
        for axis in range(3):
            command = self.command_xyz[axis]
            play = min(max(self._play[axis], command - half), command + half)
            self._play[axis] = play
            self.creep[axis] += self._drift[axis] * dt
            self.position[axis] = gain * (command + width * (play - command)) + self.creep[axis]


class ManualStage:
    """The manual stage carrying Tip II's piezotube: set by hand, 0.5 µm resolution."""

    __slots__ = ("position", "resolution")

    def __init__(self, start, *, resolution: float):
        self.position = [float(v) for v in start]
        self.resolution = resolution

    def turn_to(self, x: float, y: float, z: float) -> None:
        """The operator turns the knobs; the stage lands on its resolution grid."""
        self.position = [_quantise(v, self.resolution) for v in (x, y, z)]
