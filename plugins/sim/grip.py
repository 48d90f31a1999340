"""A sphere held between the two tips, and its adhesive contact with the substrate.

Quasi-static, stepped by ``World.step`` (SPEC §4 (i)–(vi)). SI units; z up; sample frame
unless said otherwise.

- **Grasp.** When both tips touch the same free sphere, the grip forms. The squeeze is the
  overlap ``δ`` along x of the tips with the sphere's horizontal section at their heights;
  its x force is ``stiffness·δ/2`` per contact. The contacts lie below the equator, so each
  contact force pushes the sphere up and bends its cantilever down: ``F_i = −P_x·dz/ρ`` (the
  grip offset, ``F0 = F_I + F_II < 0``). The sphere centres itself between the tips.
- **Lift-off (i).** Moving the substrate down stretches a chain of springs in series:
  both cantilevers (their true ``k_n``, in parallel), the two tip–sphere contacts
  (``grip.contact_stiffness`` each, in parallel: the sphere held by friction on each tip's
  flank yields along the flank) and the sphere–substrate contact
  (``adhesion.contact_stiffness``). The tension ``T`` pulls both tips further down,
  ``F_I + F_II = F0 − T``, and the sphere comes down relative to the tips by
  ``T·(1/k_tips + 1/(2·k_contact))`` (the cantilevers bend, the contacts deform): the stage
  travels ``T/k_chain`` while the force builds.
- **Pull-off (ii).** At ``T = 2πRW`` (DMT) the contact breaks and the cantilevers spring back
  up by ``T/k_tips``; the tips slide up the sphere by that spring-back (the sphere slides
  down between the tips, ≈ 0.2 µm at 1.1 µN on 2 × 2.8 N/m), raising the grip towards the
  equator where the sphere's section is wider: the squeeze tightens and bends the
  cantilevers more, so the force jumps but not back to ``F0``. The residual is the squeeze
  of the slid geometry, not a parameter; friction keeps the slide while the sphere is
  carried and placed.
- **Snap-in (iii).** Placing, the contact re-forms when the gap falls below ``snap_range``;
  pressing on, the substrate pushes the sphere up and the force climbs back to ``F0``. A
  placed sphere, pressed and adhering, stays where it is on the substrate while the tips
  move (before pull-off it rolls to centre itself between the squeezing tips).
- **Loss.** Before pull-off the grip carries ``T`` with the cradle of the lower contacts
  (``|F0|``) and friction on the contact forces ``P_I + P_II`` plus both tips' adhesion
  (``tip_adhesion``); a weaker grip lets the
  sphere slip out sideways. A tip off the sphere's centre line by ``dy`` spends friction
  ``dy/ρ`` on the sideways squeeze, so an off-line grip holds less; beyond the friction
  cone (``dy/ρ > friction``) the tip slides off: moving the tips apart releases.
- **Stacking.** The support is the substrate or the spheres under the held one
  (``contacts.support``): placing on a layer snaps in and stops there. Carried
  sideways into a free sphere (touching it more than 60° from its top), the held sphere
  rolls it aside (a transport too low drags a first layer apart); pressed more than
  ``snap_range`` into a sphere that cannot move (another held one), it is knocked out of the
  grip (lost). A freed sphere stays where it touches (``contacts.settle``: adhesion is a
  million times its weight), or drops straight onto the first surface under it. Lifted off
  spheres, it pulls off at the sum of the pairs' DMT pull-offs (``contacts.pull_off``).
- **Release (iv)–(vi).** A tip sliding off the sphere lets go of it (its force jumps to 0).
  A tip freed from a sphere and not lifted away since (``FREED_RISE``) that comes within
  ``snap_range`` of the substrate (the release lowers it there) snaps onto it by its own
  adhesion and stays bent by ``tip_adhesion`` until it is lifted ``tip_adhesion/k_n``
  further (its pull-off); ``tip_adhesion`` is also each tip's adhesion to the sphere.
"""

from __future__ import annotations

import math

from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.contacts import pull_off, settle, support

__all__ = ["Grip"]

TIPS = ("I", "II")
TOUCH_GAP = 20e-9
"""m: a tip this close to a sphere's surface touches it for the grip (its taps reach it);
both tips touching one free sphere form the grip, and tips this far off (scaled by the
contact's slope) have left it."""
FREED_RISE = 1e-6
"""m: a tip freed from a sphere may snap onto the substrate until it is lifted this high
above it (the next task's coarse positioning lifts it to ``coarse_height``); a tip that
never held a sphere taps the substrate (tapping mode) and does not snap."""
SIDE_CONTACT = 0.5
"""A carried sphere meeting another whose contact normal is more than 60° from the vertical
(its z below this) meets it from the side: it rolls the other aside, not sets down on it."""


class Grip:
    """The grip hook of ``World``: forms, holds, loses and releases a sphere."""

    def __init__(self, sim: SimConfig, stiffness: dict[str, float]):
        self.sim = sim
        self.k_tips = stiffness["I"] + stiffness["II"]
        self.sphere = None
        self.attached = False
        self.pulled_off = False
        self.slid = 0.0
        self.tension = 0.0
        self.offset = (0.0, 0.0)
        self.parting: dict[str, object] = {}
        self.snapped: set[str] = set()
        self.freed: set[str] = set()
        """Tips freed from a sphere and not lifted ``FREED_RISE`` above the substrate since."""
        self.t = 0.0
        self.log: list[tuple[float, str]] = []
        """Ground truth for tests: (time s, "grip" | "pulloff" | "snap" | "knocked" | "lost" |
        "release")."""

    def holds(self, tip: str) -> bool:
        """True when the grip sets this tip's force (holding, parting or snapped)."""
        return (self.sphere is not None) or tip in self.parting or tip in self.snapped

    # -- stepping ---------------------------------------------------------------------------

    def step(self, world, dt: float, nearest=None) -> bool:
        """One step: freed tips part, then the grip forms (``nearest``: both tips'
        ``World.nearest_surfaces`` where things are, when the caller has them) or holds.
        True when it may have moved a sphere (it held one, or formed)."""
        self.t = world.t
        if self.parting or self.freed or self.snapped:
            self._part(world)
        if self.sphere is None:
            return self._form(world, nearest or world.nearest_surfaces())
        self._hold(world)
        return True

    def _form(self, world, nearest) -> bool:
        """Both tips pressing one free sphere (``nearest``: the tips' gaps and spheres): the
        grip forms where the sphere rests; True when it formed.

        Not on a sphere just placed while the tips part from it; a sphere the tips let go
        of unplaced (lost) may be gripped again while one of them still presses on it
        (e.g. formed by both alignment presses, dropped as Tip II backs off).
        """
        (gap_I, sphere), (gap_II, other) = nearest
        if sphere is None or sphere is not other or sphere.held:
            return False
        if sphere in self.parting.values() and not sphere.lost:
            return False
        if gap_I > TOUCH_GAP or gap_II > TOUCH_GAP:
            return False
        self.parting = {tip: s for tip, s in self.parting.items() if s is not sphere}
        self.freed.clear()
        self.sphere = sphere
        self.log.append((self.t, "grip"))
        sphere.held, sphere.lost = True, False
        rest, _ = support(sphere.radius, sphere.centre[0], sphere.centre[1],
                          world.others(sphere))
        self.attached = sphere.centre[2] - rest <= self.sim.adhesion.snap_range
        self.pulled_off = False
        self.slid = 0.0
        self.tension = 0.0
        (_, iy, iz), (_, jy, jz) = world.tip("I"), world.tip("II")
        _, cy, cz = world.sphere_lab(sphere)
        self.offset = (cy - 0.5 * (iy + jy), cz - 0.5 * (iz + jz))
        self._hold(world)
        return True

    def _hold(self, world) -> None:
        """Place the held sphere between the tips and set both tips' forces."""
        sphere, grip = self.sphere, self.sim.grip
        radius = sphere.radius
        (ix, iy, iz), (jx, jy, jz) = world.tips()
        ox, oy, oz = world.sample_offset()
        placed = self.attached and self.pulled_off
        if placed:
            self.offset = (sphere.centre[1] + oy - 0.5 * (iy + jy), self.offset[1])
        cy = 0.5 * (iy + jy) + self.offset[0]
        cz = 0.5 * (iz + jz) + self.offset[1] - self.slid
        dy_I, dz_I, dy_II, dz_II = cy - iy, cz - iz, cy - jy, cz - jz
        rho_I = math.sqrt(max(0.0, radius * radius - dy_I * dy_I - dz_I * dz_I))
        rho_II = math.sqrt(max(0.0, radius * radius - dy_II * dy_II - dz_II * dz_II))
        overlap = rho_I + rho_II - (jx - ix)
        leave = -4.0 * TOUCH_GAP * radius / max(min(rho_I, rho_II), 1e-12)
        if placed:
            cx = sphere.centre[0] + ox
            press_I, press_II = rho_I - (cx - ix), rho_II - (jx - cx)
        else:
            press_I = press_II = 0.5 * overlap
        if overlap < leave or min(press_I, press_II) < 0.5 * leave:
            self._let_go(world)
            return
        sideways = max(abs(dy_I) / rho_I if rho_I else math.inf,
                       abs(dy_II) / rho_II if rho_II else math.inf)
        if sideways > grip.friction:
            self._let_go(world)
            return
        squeeze_I = grip.stiffness * max(press_I, 0.0)
        squeeze_II = grip.stiffness * max(press_II, 0.0)
        normal = squeeze_I * radius / rho_I + squeeze_II * radius / rho_II
        grip_I, grip_II = -squeeze_I * dz_I / rho_I, -squeeze_II * dz_II / rho_II
        c = sphere.centre
        x, y = (c[0], c[1]) if placed else (ix + rho_I - press_I - ox, cy - oy)
        others = world.others(sphere)
        if not self.attached and self._shove(sphere, x, y, cz - oz, others):
            self.log.append((self.t, "shoved"))
        rest, normal_z = support(radius, x, y, others)
        free_gap = cz - oz - rest
        if not self.attached and free_gap < -self.sim.adhesion.snap_range:
            self._knock(world)
            return
        pulled_off = self.pulled_off
        load = self._substrate(free_gap, sphere, sphere.pull_off_force() if normal_z == 1.0
                               else pull_off(sphere, (x, y, rest), others))
        if self.pulled_off and not pulled_off:
            self._hold(world)  # the slide of the pull-off: the slid geometry this very tick
            return
        friction = math.sqrt(grip.friction ** 2 - sideways ** 2)
        carried = friction * (normal + 2.0 * grip.tip_adhesion)
        if not self.pulled_off:
            if load > carried - grip_I - grip_II:
                self._lose(world)
                return
        elif placed and -load > carried:
            cz -= self._slip(load, carried)
            load = -carried
        world.force["I"] = grip_I - 0.5 * load
        world.force["II"] = grip_II - 0.5 * load
        if self.attached:
            cz -= load * (1.0 / self.k_tips + 0.5 / grip.contact_stiffness)
        c[0], c[1], c[2] = x, y, cz - oz

    def _substrate(self, free_gap: float, sphere, pull_off: float) -> float:
        """Tension ``T`` (N, < 0 when pressed) the support puts on the held sphere.

        ``free_gap`` is the vertical gap the sphere would have to its support without any
        support force (m): the substrate, or the spheres under it (``contacts.support``); the
        DMT contact is the same (a sphere placed on a layer snaps onto it and is pressed
        back to ``F0`` there) but for its pull-off, ``pull_off`` (N: 2πRW on the substrate,
        the pairs' 2πR*W on spheres, ``contacts.pull_off``). ``T`` stretches the chain of the
        module's docstring (Lift-off). Updates the pull-off (and with it the slide) and the snap-in.
        """
        adhesion = self.sim.adhesion
        if not self.attached:
            if free_gap > adhesion.snap_range:
                self.tension = 0.0
                return 0.0
            self.attached = True
            self.log.append((self.t, "snap"))
        tension = free_gap / self.compliance()
        if tension >= pull_off and not self.pulled_off:
            self.attached, self.pulled_off = False, True
            self.log.append((self.t, "pulloff"))
            self.slid = pull_off / self.k_tips
            tension = 0.0
        self.tension = tension
        return tension

    def _slip(self, load: float, carried: float) -> float:
        """The tips slip down a placed sphere pressed harder than friction can carry.

        The tips press a placed sphere onto its support only through friction on their
        flanks, at most ``carried`` (N: the friction on the squeeze and the tips' adhesion).
        Pressed harder (``-load``, N), they slide down it until the press is ``carried``: as
        the grip opens the squeeze falls, the press and the cantilevers' bend relax and the
        tips' forces come back towards zero before they leave the sphere (SPEC §4 (iv)).
        Returns the slide (m, < 0: the sphere rises between the tips by that much).
        """
        shift = (load + carried) * self.compliance()
        self.slid += shift
        self.tension = -carried
        return shift

    def compliance(self) -> float:
        """m/N: the chain's compliance, cantilevers, tip–sphere and sphere–substrate contacts
        in series (``1/k_chain``)."""
        return (1.0 / self.k_tips + 0.5 / self.sim.grip.contact_stiffness
                + 1.0 / self.sim.adhesion.contact_stiffness)

    # -- endings ----------------------------------------------------------------------------

    def slip(self, world) -> bool:
        """Make a held sphere slip out now (fault injection); False when nothing is held."""
        if self.sphere is None:
            return False
        self._lose(world)
        return True

    def _lose(self, world) -> None:
        """The sphere slips out sideways and falls back onto the substrate."""
        sphere = self.sphere
        sphere.lost = True
        c = sphere.centre
        ty = 0.5 * (world.tip_in_sample("I")[1] + world.tip_in_sample("II")[1])
        side = 1.0 if c[1] >= ty else -1.0
        c[1] = ty + side * (sphere.radius + self.sim.adhesion.snap_range)
        self._free(world)

    def _shove(self, sphere, x: float, y: float, z: float, others) -> bool:
        """Roll the free spheres the carried one meets from the side out of its way.

        A contact more than 60° from the other sphere's top (``SIDE_CONTACT``) is a push,
        not a place to set the sphere down: the other sphere rolls along the line of
        centres (rolling resistance, ≈ 1 % of a pull-off, is far below what the grip holds)
        to clear the carried one by twice the snap range, then settles among the rest.
        True if any sphere moved.
        """
        clear = 2.0 * self.sim.adhesion.snap_range
        moved = False
        for other in others:
            o = other.centre
            reach = sphere.radius + other.radius
            rise = z - o[2]
            if other.held or rise >= SIDE_CONTACT * reach or -rise >= reach + clear:
                continue
            need = math.sqrt((reach + clear) ** 2 - rise * rise)
            dx, dy = o[0] - x, o[1] - y
            distance = math.hypot(dx, dy)
            if distance >= need or distance == 0.0:
                continue
            o[0], o[1] = x + dx * need / distance, y + dy * need / distance
            settle(other, [s for s in others if s is not other])
            moved = True
        return moved

    def _knock(self, world) -> None:
        """Pressed into a sphere that cannot make way: knocked out of the grip, lost."""
        self.sphere.lost = True
        self.log.append((self.t, "knocked"))
        self._free(world)

    def _let_go(self, world) -> None:
        """The tips slide off or leave the sphere: a sphere not yet placed is lost."""
        if not (self.attached and self.pulled_off):
            self.sphere.lost = True
        self._free(world)

    def _free(self, world) -> None:
        sphere = self.sphere
        self.log.append((self.t, "lost" if sphere.lost else "release"))
        sphere.held = False
        settle(sphere, world.others(sphere))
        self.sphere = None
        self.attached = False
        for tip in TIPS:
            self.parting[tip] = sphere
            self.freed.add(tip)
            world.force[tip] = 0.0
        self._part(world)

    def _part(self, world) -> None:
        """Freed tips: no push on the sphere they left until clear; snap onto the substrate
        within ``snap_range`` (while freed), stay bent until lifted past their pull-off."""
        snap_range = self.sim.adhesion.snap_range
        for tip in list(self.parting):
            sphere = self.parting[tip]
            x, y, z = world.tip_in_sample(tip)
            c = sphere.centre
            if math.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) > sphere.radius:
                del self.parting[tip]
            elif tip not in self.snapped:
                world.force[tip] = 0.0
        for tip in list(self.freed):
            z = world.tip_in_sample(tip)[2]
            if z <= snap_range:
                self.snapped.add(tip)
            elif z > FREED_RISE:
                self.freed.discard(tip)
        adhesion, k_n = self.sim.grip.tip_adhesion, 0.5 * self.k_tips
        for tip in list(self.snapped):
            if world.tip_in_sample(tip)[2] > snap_range + adhesion / k_n:
                self.snapped.discard(tip)
                world.force[tip] = 0.0
            else:
                world.force[tip] = -adhesion
