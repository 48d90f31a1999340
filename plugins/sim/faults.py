"""Faults the simulated rig can suffer, injected with ``dualtip run --sim-fault KIND@TIME``.

Each fault is armed at a simulated time ``at`` (s) and applied by ``World.step`` after the
physics of every step (``World.faults``), so it may change the world's state (a frozen
tube, a lost sphere) and what the sensors will report (amplitudes, forces). The sizes are
in ``config/sim.yaml`` under ``faults``. What the supervisor does about each (its
documented end state, asserted by tests/test_sim_faults.py) is in each class's docstring
and in the table of docs/faults.md.
"""

from __future__ import annotations

from dualtip.plugins.sim.rig import SimRig
from dualtip.plugins.sim.world import World

__all__ = ["FAULTS", "SimFault", "inject"]

PHOTODIODE_CHANNELS = ("amplitude_I", "amplitude_II", "deflection_I", "deflection_II")


class SimFault:
    """A fault armed at ``at`` (s); ``strike`` runs on every step from then on."""

    kind = ""

    def __init__(self, at: float, rig: SimRig):
        self.at, self.rig = at, rig

    def apply(self, world: World) -> None:
        if world.t >= self.at - 1e-12:
            self.strike(world)

    def strike(self, world: World) -> None:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}(at={self.at:g} s)"


class PhotodiodeDropout(SimFault):
    """Both photodiodes' acquisition returns NaN volts from ``at`` on.

    End state: ``fault`` on the first NaN sample ("photodiode I amplitude not finite");
    the phase never sees it, the haptic force ramps to zero.
    """

    kind = "photodiode_dropout"

    def strike(self, world: World) -> None:
        self.rig.sim_dropout.update(PHOTODIODE_CHANNELS)


class FrozenPiezotube(SimFault):
    """The piezotube stops following its commands (``Piezotube.frozen``); it still creeps.

    Open loop, so nothing reads it back. End state: while the supervisor lowers Tip II to
    detect the substrate the tip never gets there; the set-point runs into the tube's travel
    and the loop faults ("piezotube set-point reached its travel limit while
    task1.coarse.lowerII drove it"). A freeze after the detection leaves the run going.
    """

    kind = "frozen_piezotube"

    def strike(self, world: World) -> None:
        world.piezotube.frozen = True


class AmplitudeDrift(SimFault):
    """Both tips' amplitudes read high by ``drift_rate · (t − at)`` (m).

    End state: ``fault`` once an amplitude exceeds its tip's latched free amplitude by
    ``safety.amplitude_excess`` ("amplitude of Tip I … (amplitude drift)"); before any A0
    is latched the drift goes unnoticed.
    """

    kind = "amplitude_drift"

    def strike(self, world: World) -> None:
        offset = world.sim.faults.drift_rate * (world.t - self.at)
        for tip in world.amplitude:
            world.amplitude[tip] += offset


class ForceSpike(SimFault):
    """Tip I's deflection force jumps by ``spike_force`` (N) for ``spike_duration`` (s).

    End state: ``fault`` on the first spiked sample ("force on Tip I … (force spike)") when
    ``spike_force`` exceeds ``safety.max_tip_force``.
    """

    kind = "force_spike"

    def strike(self, world: World) -> None:
        faults = world.sim.faults
        if world.t < self.at + faults.spike_duration:
            world.force["I"] += faults.spike_force


class SphereSlip(SimFault):
    """A held sphere slips out of the gripper once, at ``at``.

    The grip model loses its sphere as it does when a grip is too weak (``Grip.slip``): the
    sphere is marked ``lost`` and falls beside the tips, both forces fall back to zero.
    When no sphere is held it does nothing.

    End state: not a fault of the supervisor's own: both forces fall back to zero, which
    the pick-and-place phases' loss detection reads as a lost sphere. With no sphere held
    (no grip yet) the run ends as it would without the fault.
    """

    kind = "sphere_slip"

    def __init__(self, at: float, rig: SimRig):
        super().__init__(at, rig)
        self.done = False

    def strike(self, world: World) -> None:
        if self.done:
            return
        self.done = True
        world.grip.slip(world)


FAULTS: dict[str, type[SimFault]] = {
    cls.kind: cls
    for cls in (PhotodiodeDropout, FrozenPiezotube, AmplitudeDrift, ForceSpike, SphereSlip)
}


def inject(rig: SimRig, kind: str, at: float) -> SimFault:
    """Arm fault ``kind`` at time ``at`` (s) on ``rig``'s world (``SimRig.sim_arm``);
    KeyError for an unknown kind."""
    fault = FAULTS[kind](at, rig)
    rig.sim_arm(fault)
    return fault
