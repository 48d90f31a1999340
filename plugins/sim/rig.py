"""The simulated rig adapter: the real rig's signatures over the simulated world.

Measurements leave as photodiode volts through the rig's *true* constants (the supervisor
applies Eq. 1 and 2 with its calibrated ones). Sim-only knobs are prefixed ``sim_``. The
world stays private to these objects (``_world``): what the supervisor and the operator
are handed gives measurements and takes commands, never the truth.
"""

from __future__ import annotations

from dualtip.plugins.sim.world import World
from dualtip.supervisor.rig import Reading

__all__ = ["Controls", "SimRig", "VirtualClock"]


class SimRig:
    """Implements ``dualtip.supervisor.rig.Rig`` on a ``World``."""

    def __init__(self, world: World):
        self._world = world
        self._reading = Reading()
        constants = world.constants
        self._beta = (constants.beta["I"], constants.beta["II"])
        self._gain = (constants.sensitivity["I"], constants.sensitivity["II"])
        self._noise_a = world.sim.tapping.noise
        self._noise_f = world.sim.force_noise
        self.sim_dropout: set[str] = set()
        sigmas = (world.nanostage.readback_noise, world.motorized.readback_noise)
        self._readback_sigmas = sigmas if all(sigmas) else None
        """Both stages' readback noise (m) when both have some: ``read`` then takes the
        tick's ten normals at once, in the order the photodiodes and the stages' own
        ``readback`` take them."""

    def read(self) -> Reading:
        w, r = self._world, self._reading
        sigmas = self._readback_sigmas
        noise, i = w.noise.span(4 if sigmas is None else 10)
        amplitude, force, noise_a, noise_f = w.amplitude, w.force, self._noise_a, self._noise_f
        (beta_I, beta_II), (gain_I, gain_II) = self._beta, self._gain
        r.t = w.t
        r.amplitude_I = (amplitude["I"] + noise_a * noise[i]) / beta_I
        r.amplitude_II = (amplitude["II"] + noise_a * noise[i + 1]) / beta_II
        r.deflection_I = (force["I"] + noise_f * noise[i + 2]) / gain_I
        r.deflection_II = (force["II"] + noise_f * noise[i + 3]) / gain_II
        if self.sim_dropout:
            for name in self.sim_dropout:
                setattr(r, name, float("nan"))
        if sigmas is None:
            w.nanostage.readback(r.nanostage)
            w.motorized.readback(r.motorized)
            return r
        sigma, p, out = sigmas[0], w.nanostage.position, r.nanostage
        out[0] = p[0] + sigma * noise[i + 4]  # ClosedLoopStage.readback, inline
        out[1] = p[1] + sigma * noise[i + 5]
        out[2] = p[2] + sigma * noise[i + 6]
        sigma, p, out = sigmas[1], w.motorized.position, r.motorized
        out[0] = p[0] + sigma * noise[i + 7]
        out[1] = p[1] + sigma * noise[i + 8]
        out[2] = p[2] + sigma * noise[i + 9]
        return r

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        if actuator == "nanostage":
            self._world.nanostage.command(x, y, z)
        elif actuator == "piezotube":
            self._world.piezotube.command(x, y, z)
        elif actuator == "motorized":
            self._world.motorized.command(x, y, z)
        else:
            raise ValueError(f"unknown actuator {actuator!r}")

    def stop(self) -> None:
        w = self._world
        w.nanostage.command(*w.nanostage.position)
        w.motorized.command(*w.motorized.position)

    def sim_arm(self, fault) -> None:
        """Arm a ``dualtip.plugins.sim.faults.SimFault`` on the simulated world."""
        self._world.faults.append(fault)


class Controls:
    """The rig's hand controls, as a person has them: the motorized stage's jog box (Tip I)
    and the manual stage's knobs (Tip II), each moving its tip by a relative amount.

    ``coarse_height`` and ``coarse_clearance`` (m) are the simulation's settings for how the
    operator places the tips by eye (``sim.yaml``), as plain values.
    """

    __slots__ = ("_manual", "_motorized", "coarse_clearance", "coarse_height")

    def __init__(self, world: World):
        self._motorized, self._manual = world.motorized, world.manual
        self.coarse_height = world.sim.coarse_height
        self.coarse_clearance = world.sim.coarse_clearance

    def move_tip(self, name: str, dx: float, dy: float, dz: float) -> None:
        """Move Tip I (motorized jog) or Tip II (manual knobs) by a displacement, m."""
        if name == "I":
            p = self._motorized.setpoint
            self._motorized.command(p[0] + dx, p[1] + dy, p[2] + dz)
        else:
            p = self._manual.position
            self._manual.turn_to(p[0] + dx, p[1] + dy, p[2] + dz)


class VirtualClock:
    """Implements ``dualtip.supervisor.rig.Clock``: simulated time advanced in steps of ``dt`` (s).

    Waiting steps the operator (and so the handle) and the world, so the simulation runs
    as fast as the computer allows. Between the two, the console commands the operator
    pressed in its step go to the world's scorer (``World.witness``): the operator reports
    nothing else and holds nothing of the world. Last, the world's noise is drawn ahead
    (`BlockNormals.top_up`), so the next tick's read draws none.
    """

    realtime = False

    def __init__(self, world: World, operator, dt: float):
        self._world, self._operator, self.dt = world, operator, dt
        self._t = 0.0

    def now(self) -> float:
        return self._t

    def wait_until(self, t: float) -> None:
        dt, world, operator = self.dt, self._world, self._operator
        while self._t + 0.5 * dt <= t:
            operator.step(dt)
            for pressed in operator.take_pressed():
                world.witness(*pressed)
            world.step(dt)
            self._t += dt
        world.noise.top_up()  # the next tick's read finds its normals drawn
