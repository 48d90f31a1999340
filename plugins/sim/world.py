"""The simulated rig's physics: stages, tips, sample, spheres, tapping amplitude.

Frames: the *lab* frame holds the tips. The *sample* frame is carried by the nanostage:
``lab = sample + nanostage position + thermal drift``; the glass substrate is the sample's
plane z = 0 and spheres are stored by their centre in the sample frame. Tip I sits on the
motorized stage; Tip II on the manual stage plus the piezotube. SI units throughout.

This module is the only owner of ground truth: the true sphere centres and radii (the
protocol's map is only near them, ``dualtip.plugins.sim.setup``), the true constants
(``dualtip.plugins.sim.calibration``) and the amplitude curve
(``dualtip.plugins.sim.tapping``). Adapters expose measurements; the simulated operator
sees only noisy microscope looks; the run summary and benchmarks read it through the
evaluator (``dualtip.plugins.sim.evaluator``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dualtip.plugins.sim.calibration import TrueConstants
from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.contacts import PULL_OFF, adhesive_load, push, separate, settle
from dualtip.plugins.sim.grip import TOUCH_GAP, Grip
from dualtip.plugins.sim.stages import ClosedLoopStage, ManualStage, Piezotube
from dualtip.plugins.sim.streams import CALIBRATION, BlockNormals, seeded
from dualtip.plugins.sim.tapping import AmplitudeCurve
from dualtip.supervisor.inputs.rig_config import RigConfig

__all__ = ["PULL_OFF", "Sphere", "World"]

TIPS = ("I", "II")
ON_SUBSTRATE = 1e-9
"""m: a sphere whose centre is within this of its radius rests on the substrate (else on
other spheres)."""
FAR = 1e-12
"""m: a sphere whose centre lies further than ``gap + radius + FAR`` from a tip along x
cannot be nearer than ``gap`` (its distance is at least that offset): ``nearest_surface``
skips its distance. ``FAR`` dwarfs the rounding of the comparison (≈ 1e-21 m at these
sizes), so the skipped sphere's gap, computed, would not have been below ``gap`` either."""


@dataclass(slots=True)
class Sphere:
    """A microsphere: centre in the sample frame (m), radius (m), work of adhesion (J/m²),
    and the contact model of its adhesion (a key of ``PULL_OFF``)."""

    id: str
    centre: list[float]
    radius: float
    work: float
    held: bool = False
    lost: bool = False
    model: str = "dmt"

    def pull_off_force(self) -> float:
        """Pull-off from the substrate (N): 2πRW (DMT) or 1.5πRW (JKR)."""
        return PULL_OFF[self.model] * math.pi * self.radius * self.work


class World:
    """Everything physical, stepped by the virtual clock with an explicit ``dt`` (s).

    ``constants`` are the true constants; by default drawn about ``rig``'s calibrated ones
    with ``sim.calibration_spread`` from the seed's ``CALIBRATION`` stream.
    """

    def __init__(self, rig: RigConfig, sim: SimConfig, spheres: list[Sphere], seed: int,
                 constants: TrueConstants | None = None):
        self.rig, self.sim = rig, sim
        self.constants = constants or TrueConstants.draw(rig, sim, seeded(seed, CALIBRATION))
        self.curve = AmplitudeCurve(sim.tapping)
        self.rng = np.random.default_rng(seed)
        self.noise = BlockNormals(self.rng)
        """The physics noise: every draw from ``rng`` after set-up goes through it."""
        self.t = 0.0
        self.spheres = spheres
        self.nanostage = ClosedLoopStage(
            (0.0, 0.0, 0.0),
            resolution=rig.stages.nanostage.resolution,
            settle_time=sim.nanostage.settle_time,
            readback_noise=sim.nanostage.readback_noise,
            noise=self.noise,
        )
        self.motorized = ClosedLoopStage(
            (-20e-6, 0.0, 12e-6),
            resolution=rig.stages.motorized.resolution,
            settle_time=0.05,
            readback_noise=rig.stages.motorized.resolution / 4.0,
            noise=self.noise,
        )
        self.manual = ManualStage((20e-6, 0.0, 12e-6), resolution=rig.stages.manual.resolution)
        self.piezotube = Piezotube(
            width=self.constants.tube_hysteresis,
            gain=self.constants.tube_gain,
            span=sim.piezotube.hysteresis_span,
            drift=sim.piezotube.drift,
            rng=self.rng,
        )
        self.drift = [0.0, 0.0, 0.0]
        self._walk = (math.nan, 0.0)
        """(dt s, the sample drift's random-walk step for it, m): ``sample_drift·√dt``."""
        self.amplitude = {"I": sim.tapping.free_amplitude, "II": sim.tapping.free_amplitude}
        self.force = {"I": 0.0, "II": 0.0}
        self.pressing: dict[str, Sphere] = {}
        """The free sphere each tip is in contact with since it last pressed on it (the
        contact ends once the tip is ``TOUCH_GAP`` off)."""
        self.grip = Grip(sim, self.constants.stiffness)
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

    def tips(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Lab positions of both tip apices (``tip("I")``, ``tip("II")``), m."""
        p, m, q = self.motorized.position, self.manual.position, self.piezotube.position
        return (p[0], p[1], p[2]), (m[0] + q[0], m[1] + q[1], m[2] + q[2])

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

    def nearest_surfaces(self) -> tuple[tuple[float, Sphere | None],
                                        tuple[float, Sphere | None]]:
        """``nearest_surface`` of Tip I and of Tip II, in one pass over the spheres (the same
        arithmetic as two calls)."""
        n, d = self.nanostage.position, self.drift
        ox, oy, oz = n[0] + d[0], n[1] + d[1], n[2] + d[2]
        p, m, q = self.motorized.position, self.manual.position, self.piezotube.position
        x1, y1, z1 = p[0] - ox, p[1] - oy, p[2] - oz
        x2, y2, z2 = m[0] + q[0] - ox, m[1] + q[1] - oy, m[2] + q[2] - oz
        gap1, near1, gap2, near2, sqrt = z1, None, z2, None, math.sqrt
        for sphere in self.spheres:
            c, radius = sphere.centre, sphere.radius
            cx, cy, cz = c[0], c[1], c[2]
            dx = x1 - cx
            if not abs(dx) - radius > gap1 + FAR:
                g = sqrt(dx ** 2 + (y1 - cy) ** 2 + (z1 - cz) ** 2) - radius
                if g < gap1:
                    gap1, near1 = g, sphere
            dx = x2 - cx
            if not abs(dx) - radius > gap2 + FAR:
                g = sqrt(dx ** 2 + (y2 - cy) ** 2 + (z2 - cz) ** 2) - radius
                if g < gap2:
                    gap2, near2 = g, sphere
        return (gap1, near1), (gap2, near2)

    def nearest_surface(self, name: str) -> tuple[float, Sphere | None]:
        """Gap from a tip to the nearest surface (m) and the sphere it belongs to, if any."""
        n, d = self.nanostage.position, self.drift
        if name == "I":
            p = self.motorized.position
            tx, ty, tz = p[0], p[1], p[2]
        else:
            m, q = self.manual.position, self.piezotube.position
            tx, ty, tz = m[0] + q[0], m[1] + q[1], m[2] + q[2]
        x, y, z = tx - (n[0] + d[0]), ty - (n[1] + d[1]), tz - (n[2] + d[2])
        gap, nearest, sqrt = z, None, math.sqrt
        for sphere in self.spheres:
            c, radius = sphere.centre, sphere.radius
            dx = x - c[0]
            if abs(dx) - radius > gap + FAR:  # too far along x to be nearer (``FAR``)
                continue
            g = sqrt(dx ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - radius
            if g < gap:
                gap, nearest = g, sphere
        return gap, nearest

    def witness(self, task_index: int, sphere_id: str, phase: str, command: str) -> None:
        """The console received ``command`` during ``phase`` (e.g. ``alignI.contact``).

        A confirmed alignment contact is scored at that instant: ``alignment`` gets the
        y distance (m) between the tip apex and the sphere's centre. The simulated clock
        passes on what the operator pressed (``SimOperator.take_pressed``); truth stays
        here until the evaluator reads it, and the loop never sees this.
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
        """Advance the world by ``dt`` seconds.

        Each tip's nearest surface is found once a step, both tips in one pass: the grip's
        forming test and the tapping share it, unless the grip (holding, forming) or Tip I's
        push may have moved a sphere in between (then it is found again where things are
        now).
        """
        self.t += dt
        self.nanostage.step(dt)
        self.motorized.step(dt)
        self.piezotube.step(dt)
        walk_dt, walk = self._walk
        if dt != walk_dt:
            walk = self.sim.sample_drift * math.sqrt(dt)
            self._walk = (dt, walk)
        if walk:
            z, i = self.noise.span(3)
            drift = self.drift
            drift[0] += walk * z[i]
            drift[1] += walk * z[i + 1]
            drift[2] += walk * z[i + 2]
        grip, near = self.grip, None
        if grip is not None:
            if grip.sphere is None:
                near = self.nearest_surfaces()
                if grip.step(self, dt, near):
                    near = None
            else:
                grip.step(self, dt)
            if near is None and grip.holds("I"):  # Tip I's tap will push nothing
                near = self.nearest_surfaces()
        if self._tap("I", near[0] if near is not None else self.nearest_surface("I")):
            near = None
        self._tap("II", near[1] if near is not None else self.nearest_surface("II"))
        for fault in self.faults:
            fault.apply(self)

    def _tap(self, name: str, nearest: tuple[float, Sphere | None]) -> bool:
        """Tapping amplitude of one tip, and the push it gives a sphere it presses on;
        ``nearest`` is the tip's ``nearest_surface``. True when it pushed a sphere.

        A contact with a free sphere begins when the tip first presses on it (gap < 0) and
        ends once the tip is ``TOUCH_GAP`` off; each new contact nudges the sphere away by
        ``tapping.tap_nudge``.
        """
        gap, sphere = nearest
        self.amplitude[name] = self.curve(gap)
        if sphere is None or gap > TOUCH_GAP:
            self.pressing.pop(name, None)
        grip = self.grip
        if grip is not None and (grip.sphere is not None or name in grip.parting
                                 or name in grip.snapped):  # grip.holds(name), inline
            return False
        if sphere is None:
            self.force[name] = self.constants.stiffness[name] * max(0.0, -gap)
            return False
        self.force[name] = 0.0
        if gap < 0.0 and not sphere.held:
            nudge = 0.0
            if self.pressing.get(name) is not sphere:
                self.pressing[name] = sphere
                nudge = self.sim.tapping.tap_nudge
            self._push(sphere, name, -gap, nudge)
            return True
        return False

    def _push(self, sphere: Sphere, name: str, press: float, nudge: float) -> None:
        """Roll a free sphere a tip presses on along the horizontal contact normal.

        The tip presses ``press`` (m) into the sphere (the tip and the nylon indent, the
        cantilever bends) up to ``tapping.press_depth``; the first tap of a contact nudges
        the sphere away by ``nudge`` (m). Pressed deeper, the sphere rolls ahead of the tip
        until the press is back at ``press_depth``, if the contact force on the excess
        (lateral stiffness × excess) beats rolling resistance (a fraction of the pull-off
        force). The rolled sphere does not enter another (``contacts.push``): meeting one it
        stops at touch and goes round it only by sliding at their adhering contact against
        friction, so the tip presses deeper (its amplitude falls) while it jams or slides;
        the other stays put (held by its own adhesion). The tip's push on the sphere is taken
        as ``lateral_stiffness`` on the press beyond ``press_depth``: per m of horizontal
        advance the press changes by the horizontal share of the contact's normal.

        A sphere resting on others (off the substrate) stays put unless that push beats
        friction on its contacts' adhesive load (``contacts.adhesive_load``); beyond it, it
        is pushed off them: moved ahead, out of them, and left where it then touches
        (``contacts.settle``).
        """
        depth = self.sim.tapping.press_depth
        resistance = self.sim.adhesion.rolling_resistance * sphere.pull_off_force()
        rolls = self.sim.grip.lateral_stiffness * (press - depth) >= resistance
        if not rolls and nudge == 0.0:
            return
        x, y, z = self.tip_in_sample(name)
        c = sphere.centre
        dx, dy, dz = c[0] - x, c[1] - y, c[2] - z
        rho = math.hypot(dx, dy)
        reach = sphere.radius - depth
        if rho == 0.0 or abs(dz) >= reach:
            return
        ahead = math.sqrt(reach * reach - dz * dz)
        move = nudge + (max(ahead - rho, 0.0) if rolls else 0.0)
        adhesion, others = self.sim.adhesion, self.others(sphere)
        if c[2] > sphere.radius + ON_SUBSTRATE:
            load = adhesive_load(sphere, others)
            if self.sim.grip.lateral_stiffness * (press - depth) <= adhesion.friction * load:
                return
            c[0] += move * dx / rho
            c[1] += move * dy / rho
            for _ in range(8):
                if not separate(sphere, others):
                    break
            settle(sphere, others)
            return
        push(sphere, (dx, dy), move, others,
             stiffness=self.sim.grip.lateral_stiffness * ahead / reach,
             friction=adhesion.friction, resistance=resistance)

    def others(self, sphere: Sphere) -> list[Sphere]:
        """Every sphere but ``sphere`` (the obstacles and supports it may touch)."""
        return [other for other in self.spheres if other is not sphere]
