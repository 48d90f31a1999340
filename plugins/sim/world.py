"""The simulated rig's physics: stages, tips, sample, spheres, tapping amplitude.

Frames: the *lab* frame holds the tips. The *sample* frame is carried by the nanostage:
``lab = sample + nanostage position + thermal drift``; the glass substrate is the sample's
plane z = 0 and spheres are stored by their centre in the sample frame. Tip I sits on the
motorized stage; Tip II on the manual stage plus the piezotube. SI units throughout.

This module is the only owner of ground truth. Adapters expose measurements; the
simulated operator sees only a microscope estimate; the run summary reads final positions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.contacts import separate
from dualtip.plugins.sim.grip import Grip
from dualtip.plugins.sim.judge import judged
from dualtip.plugins.sim.stages import ClosedLoopStage, ManualStage, Piezotube
from dualtip.supervisor.inputs.rig_config import RigConfig

__all__ = ["Sphere", "World"]

TIPS = ("I", "II")


@dataclass(slots=True)
class Sphere:
    """A microsphere: centre in the sample frame (m), radius (m), work of adhesion (J/m²)."""

    id: str
    centre: list[float]
    radius: float
    work: float
    held: bool = False
    lost: bool = False

    def pull_off_force(self) -> float:
        """DMT pull-off from the substrate, 2πRW (N)."""
        return 2.0 * math.pi * self.radius * self.work


class World:
    """Everything physical, stepped by the virtual clock with an explicit ``dt`` (s)."""

    def __init__(self, rig: RigConfig, sim: SimConfig, spheres: list[Sphere], seed: int):
        self.rig, self.sim = rig, sim
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        self.spheres = spheres
        self.nanostage = ClosedLoopStage(
            (0.0, 0.0, 0.0),
            resolution=rig.stages.nanostage.resolution,
            settle_time=sim.nanostage.settle_time,
            readback_noise=sim.nanostage.readback_noise,
            rng=self.rng,
        )
        self.motorized = ClosedLoopStage(
            (-20e-6, 0.0, 12e-6),
            resolution=rig.stages.motorized.resolution,
            settle_time=0.05,
            readback_noise=rig.stages.motorized.resolution / 4.0,
            rng=self.rng,
        )
        self.manual = ManualStage((20e-6, 0.0, 12e-6), resolution=rig.stages.manual.resolution)
        self.piezotube = Piezotube(
            width=sim.piezotube.hysteresis,
            span=sim.piezotube.hysteresis_span,
            drift=sim.piezotube.drift,
            rng=self.rng,
        )
        self.drift = [0.0, 0.0, 0.0]
        self.amplitude = {"I": sim.tapping.free_amplitude, "II": sim.tapping.free_amplitude}
        self.force = {"I": 0.0, "II": 0.0}
        self.grip = Grip(rig, sim)
        self.faults: list = []
        self.alignment: dict[tuple[int, str], float] = {}
        """|y_tip − y_centre| (m) when the operator confirmed contact, by (task, tip)."""
        self.lines: dict[int, tuple[float, float]] = {}
        """The sphere's x, y (m) when the operator confirmed Tip I's contact, by task: where a
        push starts and the line it moves it along."""

    # -- geometry -----------------------------------------------------------------------

    def sample_offset(self) -> tuple[float, float, float]:
        """Lab position of the sample frame's origin, m."""
        n, d = self.nanostage.position, self.drift
        return n[0] + d[0], n[1] + d[1], n[2] + d[2]

    def tip(self, name: str) -> tuple[float, float, float]:
        """Lab position of a tip apex, m."""
        if name == "I":
            p = self.motorized.position
            return p[0], p[1], p[2]
        m, q = self.manual.position, self.piezotube.position
        return m[0] + q[0], m[1] + q[1], m[2] + q[2]

    def tip_in_sample(self, name: str) -> tuple[float, float, float]:
        """Tip apex in the sample frame, m."""
        tx, ty, tz = self.tip(name)
        ox, oy, oz = self.sample_offset()
        return tx - ox, ty - oy, tz - oz

    def sphere_lab(self, sphere: Sphere) -> tuple[float, float, float]:
        ox, oy, oz = self.sample_offset()
        c = sphere.centre
        return c[0] + ox, c[1] + oy, c[2] + oz

    def sphere(self, sphere_id: str) -> Sphere:
        for sphere in self.spheres:
            if sphere.id == sphere_id:
                return sphere
        raise KeyError(sphere_id)

    def nearest_surface(self, name: str) -> tuple[float, Sphere | None]:
        """Gap from a tip to the nearest surface (m) and the sphere it belongs to, if any."""
        x, y, z = self.tip_in_sample(name)
        gap, nearest = z, None
        for sphere in self.spheres:
            c = sphere.centre
            g = math.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - sphere.radius
            if g < gap:
                gap, nearest = g, sphere
        return gap, nearest

    def report(self, context) -> dict:
        """Ground truth for the run summary: where the task's sphere ended up (sample frame)
        and the verdict on it (``judge.judged``: error to the true target, misplaced, pocket).
        Only the summary and benchmarks call this, never the loop.
        """
        sphere = self.sphere(context.task.sphere)
        report = {
            "final_m": list(sphere.centre),
            "radius_m": sphere.radius,
            **judged(context, self.spheres, self.lines.get(context.index)),
        }
        alignment = {}
        for tip in TIPS:
            fit = context.fits.get(tip)
            error = self.alignment.get((context.index, tip))
            if fit is not None or error is not None:
                alignment[tip] = {
                    "error_nm": None if error is None else error * 1e9,
                    "estimator": None if fit is None else fit.estimator,
                }
        if alignment:
            report["alignment"] = alignment
        return report

    def witness(self, task_index: int, sphere_id: str, phase: str, command: str) -> None:
        """The console received ``command`` during ``phase`` (e.g. ``alignI.contact``).

        A confirmed alignment contact is scored at that instant: ``alignment`` gets the
        y distance (m) between the tip apex and the sphere's centre. Truth stays here; the
        operator only reports what it pressed, and the loop never sees this.
        """
        group, _, leaf = phase.partition(".")
        if command != "confirm" or leaf != "contact" or group not in ("alignI", "alignII"):
            return
        tip = group[len("align"):]
        _, y, _ = self.tip_in_sample(tip)
        centre = self.sphere(sphere_id).centre
        self.alignment[(task_index, tip)] = abs(y - centre[1])
        if tip == "I":
            self.lines[task_index] = (centre[0], centre[1])

    # -- dynamics -----------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance the world by ``dt`` seconds."""
        self.t += dt
        self.nanostage.step(dt)
        self.motorized.step(dt)
        self.piezotube.step(dt)
        walk = self.sim.sample_drift * math.sqrt(dt)
        if walk:
            noise = self.rng.normal(0.0, walk, 3).tolist()
            for axis in range(3):
                self.drift[axis] += noise[axis]
        if self.grip is not None:
            self.grip.step(self, dt)
        for name in TIPS:
            self._tap(name, dt)
        for fault in self.faults:
            fault.apply(self)

    def _tap(self, name: str, dt: float) -> None:
        """Tapping amplitude of one tip, and the push it gives a sphere it touches."""
        tapping = self.sim.tapping
        gap, sphere = self.nearest_surface(name)
        self.amplitude[name] = min(tapping.free_amplitude, max(gap, tapping.residual))
        if self.grip is not None and self.grip.holds(name):
            return
        if sphere is None:
            self.force[name] = self.rig_stiffness(name) * max(0.0, -gap)
            return
        self.force[name] = 0.0
        if gap < tapping.residual and not sphere.held:
            self._push(sphere, name, -gap, tapping.tap_nudge * dt)

    def rig_stiffness(self, name: str) -> float:
        return self.rig.cantilevers.I.k_n if name == "I" else self.rig.cantilevers.II.k_n

    def _push(self, sphere: Sphere, name: str, overlap: float, nudge: float) -> None:
        """Roll a free sphere away from a touching tip along the horizontal contact normal.

        A tapping tip nudges it by ``nudge`` (m) per step; an ``overlap`` (m) is cleared by
        rolling the sphere until the tip is on its surface, if the contact force (lateral
        stiffness × overlap, plus the tap) beats rolling resistance (a fraction of the
        pull-off force). The rolled sphere does not enter another: it slides along it
        (``contacts.separate``; the other is held by its own adhesion).
        """
        resistance = self.sim.adhesion.rolling_resistance * sphere.pull_off_force()
        push = self.sim.grip.lateral_stiffness * (max(overlap, 0.0) + nudge)
        if push < resistance:
            return
        x, y, z = self.tip_in_sample(name)
        c = sphere.centre
        dx, dy, dz = c[0] - x, c[1] - y, c[2] - z
        rho = math.hypot(dx, dy)
        if rho == 0.0 or abs(dz) >= sphere.radius:
            return
        clear = math.sqrt(sphere.radius**2 - dz * dz) - rho
        move = max(clear, 0.0) + nudge
        c[0] += move * dx / rho
        c[1] += move * dy / rho
        separate(sphere, self.others(sphere), horizontal=True)

    def others(self, sphere: Sphere) -> list[Sphere]:
        """Every sphere but ``sphere`` (the obstacles and supports it may touch)."""
        return [other for other in self.spheres if other is not sphere]
