"""Simulated positioning stages: what each actuator really does with a set-point.

Plain-float models stepped once per tick. Limits (travel) are enforced by the supervisor;
the stages only model dynamics, resolution and the actuator's imperfections.
"""

from __future__ import annotations

import math

import numpy as np
from dualtip.plugins.sim.streams import BlockNormals

__all__ = ["ClosedLoopStage", "ManualStage", "Piezotube"]


class ClosedLoopStage:
    """A closed-loop stage (nanostage, motorized): first-order settling, noisy readback.

    ``settle_time`` is the ≈ 4 τ time to settle on a step (s); ``resolution`` quantises the
    set-point (m); ``readback_noise`` is the rms noise of the position readback (m).
    """

    __slots__ = ("_alpha", "_dt", "_noise", "_normals", "_tau", "position", "resolution",
                 "setpoint")

    def __init__(self, start, *, resolution: float, settle_time: float, readback_noise: float,
                 noise: BlockNormals):
        self.position = [float(v) for v in start]
        self.setpoint = list(self.position)
        self.resolution = resolution
        self._tau = settle_time / 4.0
        self._dt = math.nan
        self._alpha = math.nan
        """The settling's share per step, ``1 − exp(−dt/τ)``, for the last ``_dt`` (s)."""
        self._noise = readback_noise
        self._normals = noise

    def command(self, x: float, y: float, z: float) -> None:
        step, setpoint = self.resolution, self.setpoint
        setpoint[0] = round(x / step) * step  # onto the resolution grid
        setpoint[1] = round(y / step) * step
        setpoint[2] = round(z / step) * step

    def step(self, dt: float) -> None:
        if dt != self._dt:
            self._dt, self._alpha = dt, 1.0 - math.exp(-dt / self._tau)
        alpha, position, setpoint = self._alpha, self.position, self.setpoint
        position[0] += alpha * (setpoint[0] - position[0])
        position[1] += alpha * (setpoint[1] - position[1])
        position[2] += alpha * (setpoint[2] - position[2])

    @property
    def readback_noise(self) -> float:
        """The rms noise of the position readback, m."""
        return self._noise

    def readback(self, out: list[float]) -> None:
        position, sigma = self.position, self._noise
        if sigma:
            z, i = self._normals.span(3)
            out[0] = position[0] + sigma * z[i]
            out[1] = position[1] + sigma * z[i + 1]
            out[2] = position[2] + sigma * z[i + 2]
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

    __slots__ = ("_drift", "_gain", "_half", "_lag", "_play", "_width", "command_xyz",
                 "creep", "frozen", "position")

    def __init__(self, *, width: float, span: float, drift: float, rng: np.random.Generator,
                 gain: float = 1.0):
        self.command_xyz = [0.0, 0.0, 0.0]
        self._play = [0.0, 0.0, 0.0]
        self.position = [0.0, 0.0, 0.0]
        self.creep = [0.0, 0.0, 0.0]
        self._lag: tuple | None = None
        """(command, the tube's position without creep) of the last step, per axis: an
        unchanged command leaves the play where it is, so only the creep moves the tube."""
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
        (x, y, z), creep, drift = self.command_xyz, self.creep, self._drift
        creep[0] += drift[0] * dt
        creep[1] += drift[1] * dt
        creep[2] += drift[2] * dt
        lag = self._lag
        if lag is None or lag[0] != x or lag[1] != y or lag[2] != z:
            lag = self._lag = self._follow(x, y, z)
        position = self.position
        position[0] = lag[3] + creep[0]
        position[1] = lag[4] + creep[1]
        position[2] = lag[5] + creep[2]

    def _follow(self, x: float, y: float, z: float) -> tuple:
        """Move the play to a new command: the command and the tube's position without
        creep, per axis (``gain·(command + width·(play − command))``, m)."""
        half, width, gain, plays = self._half, self._width, self._gain, self._play
        # per axis: play = min(max(play, command − half), command + half), without the calls
        px, py, pz = plays
        px = x - half if x - half > px else px
        py = y - half if y - half > py else py
        pz = z - half if z - half > pz else pz
        px = x + half if x + half < px else px
        py = y + half if y + half < py else py
        pz = z + half if z + half < pz else pz
        plays[0], plays[1], plays[2] = px, py, pz
        return (x, y, z, gain * (x + width * (px - x)), gain * (y + width * (py - y)),
                gain * (z + width * (pz - z)))


class ManualStage:
    """The manual stage carrying Tip II's piezotube: set by hand, 0.5 µm resolution."""

    __slots__ = ("position", "resolution")

    def __init__(self, start, *, resolution: float):
        self.position = [float(v) for v in start]
        self.resolution = resolution

    def turn_to(self, x: float, y: float, z: float) -> None:
        """The operator turns the knobs; the stage lands on its resolution grid."""
        step = self.resolution
        self.position = [round(x / step) * step, round(y / step) * step, round(z / step) * step]
