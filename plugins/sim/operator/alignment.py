"""Tip alignment by hand (SPEC §2 steps 2–3): feel the sphere's facing side, follow the
guide onto the grasp line, press to full contact.

The operator thinks in their own picture of the sample: ``u`` is the distance along the
tip's approach direction and ``v`` the lateral (y) offset, both relative to the sphere's
centre as a look at the microscope shows it (``LOOK`` frames: σ ≈ 0.25 µm per axis), in
metres of tip motion; the handle moves the tip by ``α_d`` per metre. Everything they know
about the sphere beyond that picture comes from the force they feel on the handle.
"""

from __future__ import annotations

from dualtip.plugins.sim.operator.core import LOOK, Behaviour, SimOperator, behaviour

__all__ = ["Contact", "Explore", "Guided"]

TOUCH = (0.35, 0.55)
"""Felt force (N) at which a stroke counts as touching, drawn per stroke."""
LIGHT = (0.45, 0.70)
"""Force (N) the operator keeps while sliding along the surface, drawn per stroke."""
TOO_HARD = 0.85
"""Force (N) at which the operator backs off at once (full contact is ≈ 0.9 N)."""
MISS_BEYOND = 1.0e-6
"""A stroke that passes this far beyond the believed centre (m) without touching missed."""
MISS_PAST_TOUCH = 0.8e-6
"""... or this far beyond the deepest touch so far (m)."""


class _Target:
    """What the prompt and the task say: which tip aligns (``tip``, its approach along x,
    ``approach``) on which sphere (``sphere``), and how far from the sphere's centre (m)
    the coarse placing put the tip (``reach``: the map's radius plus the coarse
    clearance). Read while the operator reads the prompt, before the behaviour starts."""

    __slots__ = ("approach", "reach", "sphere", "tip")

    def __init__(self, op: SimOperator):
        self.tip = "II" if op.phase.startswith("alignII.") else "I"
        self.approach = 1.0 if self.tip == "I" else -1.0
        self.sphere = op.task["sphere"]
        self.reach = op.scene[self.sphere]["radius"] + op.controls.coarse_clearance


class _Picture:
    """Converts between the operator's picture ``(u, v)`` (m) and handle positions (m)."""

    def __init__(self, op: SimOperator, target: _Target):
        self.approach = target.approach
        sx, sy, _ = op.microscope.sphere(target.sphere, frames=LOOK)
        tx, ty, _ = op.microscope.tip(target.tip, frames=LOOK)
        self.start = (self.approach * (tx - sx), ty - sy)
        self.hand0 = op.hand
        self.alpha_d = op.alpha_d

    def where(self, hand) -> tuple[float, float]:
        """The believed ``(u, v)`` of the tip for a handle position."""
        a, d = self.approach, self.alpha_d
        return (self.start[0] + d * a * (hand[0] - self.hand0[0]),
                self.start[1] + d * (hand[1] - self.hand0[1]))

    def hand(self, u: float, v: float, z: float) -> list[float]:
        """The handle position that puts the tip at ``(u, v)``."""
        a, d = self.approach, self.alpha_d
        return [self.hand0[0] + a * (u - self.start[0]) / d,
                self.hand0[1] + (v - self.start[1]) / d, z]

    def push(self, op: SimOperator) -> float:
        """The felt force against the approach (N): positive when the sphere pushes back."""
        return -self.approach * op.felt[0]


def _bring_closer(op: SimOperator, target: _Target) -> None:
    """If the microscope shows the tip further from the sphere than the coarse clearance
    (aligning Tip I moves the sample, and the sphere with it, away from Tip II), turn the
    knobs again along x: the piezotube's ±5 µm would not reach it."""
    sx, _, _ = op.microscope.sphere(target.sphere, frames=LOOK)
    tx, _, _ = op.microscope.tip(target.tip, frames=LOOK)
    side, reach = -target.approach, target.reach
    if side * (tx - sx) > reach + 1e-6:
        op.controls.move_tip(target.tip, sx + side * reach - tx, 0.0, 0.0)


class _Aligning(Behaviour):
    """An alignment leaf: reads its ``_Target`` before it starts."""

    def prepare(self, op: SimOperator) -> None:
        self.target = _Target(op)


@behaviour("alignI.explore", "alignII.explore")
class Explore(_Aligning):
    """Free-hand strokes over the facing hemisphere until the guide appears.

    Each stroke: move (retreated) to a lateral offset, approach at a hand speed of a few
    µm/s until the force says touch, slide sideways keeping a light force (the points the
    supervisor keeps come from this), back off, go to the next offset. Offsets alternate
    between the two sides of the first touch and widen until a stroke misses on that side;
    speeds, forces, slide lengths and spacing vary from stroke to stroke.
    """

    def start(self, op: SimOperator) -> None:
        super().start(op)
        _bring_closer(op, self.target)
        self.pic = _Picture(op, self.target)
        self.z = op.hand[2]
        self.u, self.v = self.pic.where(op.hand)
        self.mode = "travel"
        self.reach = {1.0: 0.0, -1.0: 0.0}
        """How far each side (+v, −v) has been explored from the first touch, m."""
        self.closed = {1.0: False, -1.0: False}
        self.side = 1.0 if op.rng.random() < 0.5 else -1.0
        self.centre_v = 0.0
        self.touch_u = -2.2e-6
        self.front_u = 0.0
        """The shallowest touch so far (m): strokes start from behind it."""
        self.miss_u = MISS_BEYOND
        self.deepest = -MISS_BEYOND
        self.first = True
        self._aim(op, v=float(op.rng.normal(0.0, 0.1e-6)))

    # -- stroke planning --------------------------------------------------------------------

    def _aim(self, op: SimOperator, v: float) -> None:
        rng = op.rng
        self.goal_v = v
        self.back_u = min(self.touch_u, self.front_u) - rng.uniform(0.4e-6, 0.8e-6)
        self.speed = rng.uniform(3e-6, 6e-6)
        self.touch = rng.uniform(*TOUCH)
        self.light = rng.uniform(*LIGHT)
        self.slide = rng.uniform(0.5e-6, 1.1e-6)
        self.wobble = rng.uniform(-0.3, 0.3)
        self.mode = "travel"

    def _next_stroke(self, op: SimOperator) -> None:
        sides = [s for s in (self.side, -self.side) if not self.closed[s]]
        if not sides:
            self.closed = {1.0: False, -1.0: False}
            self.reach = {s: op.rng.uniform(0.0, 0.6e-6) for s in (1.0, -1.0)}
            sides = [self.side]
        self.side = sides[0] if len(sides) == 1 or op.rng.random() < 0.8 else sides[1]
        start = self.reach[self.side] + op.rng.uniform(0.15e-6, 0.35e-6)
        self._aim(op, self.centre_v + self.side * start)

    # -- the hand ---------------------------------------------------------------------------

    def step(self, op: SimOperator, dt: float) -> None:
        pic = self.pic
        push = pic.push(op)
        u, v = pic.where(op.hand)
        if self.mode == "travel":
            target = pic.hand(self.back_u, self.goal_v, self.z)
            if op.move_towards(target, dt, speed=8e-6 / pic.alpha_d):
                self.mode = "approach"
        elif self.mode == "approach":
            if push >= self.touch:
                self._touched(op, u, v)
            elif u > self.miss_u:
                self._missed(op)
            else:
                self._advance(op, dt, self.speed, 0.0)
        elif self.mode == "slide":
            self._slide(op, dt, push, u, v)
        elif self.mode == "retreat":
            target = pic.hand(self.back_u, v, self.z)
            if op.move_towards(target, dt, speed=10e-6 / pic.alpha_d):
                self._next_stroke(op)

    def _advance(self, op: SimOperator, dt: float, du_rate: float, dv_rate: float) -> None:
        """Move the intent by ``(du, dv)`` rates (m/s of tip motion) for ``dt``."""
        pic = self.pic
        intent = op.intent
        intent[0] += pic.approach * du_rate * dt / pic.alpha_d
        intent[1] += dv_rate * dt / pic.alpha_d

    def _touched(self, op: SimOperator, u: float, v: float) -> None:
        if self.first:
            self.first = False
            self.centre_v = v
        self.front_u = min(self.front_u, u)
        self.touch_u = u
        self.deepest = max(self.deepest, u)
        self.miss_u = min(MISS_BEYOND, self.deepest + MISS_PAST_TOUCH)
        self.slide_end = v + self.side * self.slide
        self.mode = "slide"

    def _missed(self, op: SimOperator) -> None:
        self.closed[self.side] = True
        self.back_u = min(self.touch_u, self.front_u) - 0.6e-6
        self.mode = "retreat"

    def _slide(self, op: SimOperator, dt: float, push: float, u: float, v: float) -> None:
        """Slide sideways keeping a light force: back off when it grows, lean in when it
        fades; the stroke ends at the slide's length, or as a miss if contact is lost."""
        if push > TOO_HARD:
            self._advance(op, dt, -4e-6, 0.0)
            return
        du = 6e-6 * (self.light - push) / self.light
        dv = self.side * self.speed * 0.5 * (1.0 + self.wobble)
        self._advance(op, dt, du, dv)
        if push > 0.1:
            self.reach[self.side] = max(self.reach[self.side], self.side * (v - self.centre_v))
        if u > self.miss_u:
            self._missed(op)
        elif self.side * (v - self.slide_end) >= 0.0:
            self.back_u = self.front_u - op.rng.uniform(0.3e-6, 0.7e-6)
            self.mode = "retreat"


@behaviour("alignI.guided", "alignII.guided")
class Guided(_Aligning):
    """The guide is on screen: back off a little, let the y spring carry the hand to the
    grasp line (the hand relaxes in y), then approach slowly."""

    def start(self, op: SimOperator) -> None:
        self.pic = _Picture(op, self.target)  # the hand keeps its push: no new intent
        self.backed = 0.0
        self.settle = op.rng.uniform(0.2, 0.4)

    def step(self, op: SimOperator, dt: float) -> None:
        pic = self.pic
        op.intent[1] = op.hand[1]
        if self.backed < 0.3e-6 and pic.push(op) > 0.2:
            op.intent[0] -= pic.approach * 3e-6 * dt / pic.alpha_d
            self.backed += 3e-6 * dt
        elif op.elapsed > self.settle:
            op.intent[0] += pic.approach * 1e-6 * dt / pic.alpha_d


@behaviour("alignI.contact", "alignII.contact")
class Contact(_Aligning):
    """Keep relaxed in y and press on in x until the contact spring is felt (the force
    keeps growing past full contact), hold it a moment, confirm and let go."""

    def start(self, op: SimOperator) -> None:
        self.pic = _Picture(op, self.target)  # the hand keeps its push: no new intent
        self.press = op.rng.uniform(1.1, 1.3)
        self.held = 0.0
        self.confirmed = False

    def step(self, op: SimOperator, dt: float) -> None:
        pic = self.pic
        op.intent[1] = op.hand[1]
        if self.confirmed:
            return
        if pic.push(op) < self.press:
            op.intent[0] += pic.approach * 2e-6 * dt / pic.alpha_d
            self.held = 0.0
            return
        self.held += dt
        if self.held >= 0.15:
            op.press("confirm")
            op.intent = list(op.hand)  # stop pushing as the phase ends
            self.confirmed = True
