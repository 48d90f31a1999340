"""The simulated rig adapter: the real rig's signatures over the simulated world.

Measurements leave as photodiode volts (the supervisor applies Eq. 1 and 2). Sim-only
knobs are prefixed ``sim_``.
"""

from __future__ import annotations

import numpy as np
from dualtip.plugins.sim.world import World
from dualtip.supervisor.rig import Reading

__all__ = ["Controls", "SimRig", "VirtualClock"]


class SimRig:
    """Implements ``dualtip.supervisor.rig.Rig`` on a ``World``."""

    def __init__(self, world: World):
        self.world = world
        self._reading = Reading()
        rig = world.rig
        self._beta = {"I": rig.cantilevers.I.beta, "II": rig.cantilevers.II.beta}
        self._gain = {
            "I": rig.cantilevers.I.k_n * rig.cantilevers.I.S_n,
            "II": rig.cantilevers.II.k_n * rig.cantilevers.II.S_n,
        }
        self._noise_a = world.sim.tapping.noise
        self._noise_f = world.sim.force_noise
        self.sim_dropout: set[str] = set()

    def read(self) -> Reading:
        w, r = self.world, self._reading
        noise = w.rng.normal(0.0, 1.0, 4).tolist()
        r.t = w.t
        r.amplitude_I = (w.amplitude["I"] + self._noise_a * noise[0]) / self._beta["I"]
        r.amplitude_II = (w.amplitude["II"] + self._noise_a * noise[1]) / self._beta["II"]
        r.deflection_I = (w.force["I"] + self._noise_f * noise[2]) / self._gain["I"]
        r.deflection_II = (w.force["II"] + self._noise_f * noise[3]) / self._gain["II"]
        if self.sim_dropout:
            for name in self.sim_dropout:
                setattr(r, name, float("nan"))
        w.nanostage.readback(r.nanostage)
        w.motorized.readback(r.motorized)
        return r

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        if actuator == "nanostage":
            self.world.nanostage.command(x, y, z)
        elif actuator == "piezotube":
            self.world.piezotube.command(x, y, z)
        elif actuator == "motorized":
            self.world.motorized.command(x, y, z)
        else:
            raise ValueError(f"unknown actuator {actuator!r}")

    def stop(self) -> None:
        w = self.world
        w.nanostage.command(*w.nanostage.position)
        w.motorized.command(*w.motorized.position)


class Controls:
    """The rig's hand controls: the motorized stage's jog box and the manual stage knobs."""

    def __init__(self, world: World):
        self.world = world
        self.sim = world.sim

    def move_tip(self, name: str, dx: float, dy: float, dz: float) -> None:
        """Move Tip I (motorized jog) or Tip II (manual knobs) by a displacement, m."""
        w = self.world
        if name == "I":
            p = w.motorized.setpoint
            w.motorized.command(p[0] + dx, p[1] + dy, p[2] + dz)
        else:
            p = w.manual.position
            w.manual.turn_to(p[0] + dx, p[1] + dy, p[2] + dz)


class VirtualClock:
    """Implements ``dualtip.supervisor.rig.Clock``: simulated time advanced in steps of ``dt`` (s).

    Waiting steps the operator (and so the handle) and the world, so the simulation runs
    as fast as the computer allows.
    """

    realtime = False

    def __init__(self, world: World, operator, dt: float):
        self.world, self.operator, self.dt = world, operator, dt
        self._t = 0.0

    def now(self) -> float:
        return self._t

    def wait_until(self, t: float) -> None:
        dt = self.dt
        while self._t + 0.5 * dt <= t:
            self.operator.step(dt)
            self.world.step(dt)
            self._t += dt


def seeded(seed: int, stream: int) -> np.random.Generator:
    """An independent random stream per component, reproducible from one seed."""
    return np.random.default_rng([seed, stream])
