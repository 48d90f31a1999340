"""Automation ``part``: the tips part along y to release the placed sphere (SPEC §2 step 6)."""

from __future__ import annotations

import math

from dualtip.plugins.detectors.pickplace import Level
from dualtip.supervisor.estimation.layout import clearance
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.faults import RigFault
from dualtip.supervisor.tick.motion import AxisMove
from dualtip.supervisor.tick.signals import APPROACH, Signals

__all__ = ["LOWER_MARGIN", "NARROWER", "PART_MARGIN", "PART_SIGMAS", "Part", "contact_height",
           "lowering", "release_path", "start_setpoint"]

PART_MARGIN = 50e-9
"""m: the least clearance a parting tip keeps to a neighbouring sphere, beyond its
uncertainty."""
PART_SIGMAS = 3.0
"""The neighbour's estimated x–y σ counts this many times into its margin."""
PART_STEP = 20e-9
"""m: the step at which a parting path is checked against the neighbours."""
NARROWER = (2.0, 1.0, 0.0)
"""The σ multiples a neighbour's margin narrows to, in turn, before a tip backs off along x
that cannot leave the sphere (``release_path``)."""
MAX_STEPS = 5000
"""At most this many checks of a path (100 µm at ``PART_STEP``): bounded planning time."""
LET_GO_SHARE = 0.1
"""A parted tip has let go once its force is below this share of its grip force (or within
``lost_force`` of zero, whichever is wider): a tip that snapped onto the glass as it left the
sphere reads its adhesion bend (≈ 20 nN, SPEC §4 (vi)), not zero; a frozen actuator keeps
the grip's hundreds of nN."""
LOWER_MARGIN = 0.2e-6
"""m: a parted tip is lowered at most this much beyond the estimated glass (the slide, the
contact's compliance and drift make the estimate good to about a hundred nm)."""


def _stacking(run: RunContext) -> bool:
    return getattr(run.task.task, "place_on", "substrate") == "spheres"


def contact_height(run: RunContext, tip: str, reading: Reading) -> float:
    """The tip's height (m) above the bottom of the sphere it holds, now.

    At grasp it was ``tip_height`` (alignment's height above the glass, the scene estimate's
    note). Since then the nanostage has taken the glass down by the pick-up's z less its
    readback now (the slide at pull-off and the contacts' compliance: the sphere hangs lower
    between the tips than it was picked), and the sphere's bottom rests on the glass or, for
    ``place_on: spheres``, at its estimated centre less its radius.
    """
    task = run.task
    height = task.notes.get(f"tip_height_{tip}", run.config.alignment.h0)
    if task.pickup is None:
        return height
    above_glass = height + task.pickup[2] - reading.nanostage[2]
    if not _stacking(run):
        return above_glass
    sphere = task.task.sphere
    return above_glass - (run.scene.centre(sphere)[2] - run.scene.radius(sphere))


def lowering(run: RunContext, tip: str, reading: Reading) -> float:
    """How far (m) a parted tip may be lowered onto the glass: its height above the glass
    (``contact_height`` of a sphere on the glass) and ``LOWER_MARGIN``; 0 for a sphere
    placed on spheres (the tips part above the lower layer, no glass to reach)."""
    if _stacking(run) or run.task.pickup is None:
        return 0.0
    return max(contact_height(run, tip, reading), 0.0) + LOWER_MARGIN


def release_path(run: RunContext, tip: str, t: float,
                 height: float | None = None) -> tuple[int, float, float]:
    """``(axis, direction ±1, distance m)``: how a tip parts from the placed sphere.

    By default along y (axis 1, SPEC §2 step 6): Tip I towards −y and Tip II towards +y.
    Everything comes from the scene estimate at time ``t`` (s): each tip sits ``R − h`` below
    the placed sphere's centre (its contact at height ``h`` above the sphere's bottom:
    ``height``, ``contact_height``; the alignment's ``tip_height`` if None) and ``dx`` from it
    along x, as at grasp (``notes["tip_offset_<tip>"]``: the squeeze pressed it past the
    sphere's section), else ``ρ = √(R² − (R − h)²)``. If the opposite path runs further
    clear of every neighbour than the default one, the tip parts that way (how far each
    runs clear, not how close each comes at its far end: in a pocket the default side may
    pass a neighbour's flank 3 nm closer at 3 µm and still be clear for the 2 µm the tip
    needs, while the other is blocked after 0.3 µm — bench pyramid seed 2). It goes
    ``release_distance``, or less where a neighbour comes within its margin of the path
    (``PART_MARGIN`` plus ``PART_SIGMAS`` times its x–y σ), but at least ``ρ`` plus
    ``PART_MARGIN``: by then the tip has left the sphere's section at its height.

    If a neighbour blocks both ways along y before that (a sphere set down in a pocket has
    neighbours on both sides, and its tips sit low between their flanks), the tip backs
    away along x instead (axis 0, against its approach: the grip opens and the squeeze
    goes). Its apex rests on the sphere's surface, ``ρ − dx`` outside the tip's set-point
    (the squeeze's bend): the set-point first travels that far while the apex stays and the
    bend relaxes, then the apex goes ``R − ρ`` plus ``PART_MARGIN`` (then it is off the
    sphere at any height) or to a neighbour's margin, whichever comes first: sliding out
    along y there would sweep the tip through the neighbour's flank.

    A back-off that a neighbour's margin stops before the tip is off the sphere leaves it
    pressed whenever the bend is larger than its geometric estimate (the contacts'
    compliance: bench pyramid seed 26, Tip II still at +156 nN at the end of a 0.61 µm
    back-off that sphere 2's margin cut short). Before that, the way along y is looked for
    again with the neighbours' margins narrowed a σ at a time (``NARROWER``, down to
    ``PART_MARGIN`` alone): a sphere resolved into its true pocket sits between neighbours
    whose 3σ margins close both sides.
    """
    task, scene = run.task, run.scene
    default = 1.0 if tip == "II" else -1.0
    sphere = task.task.sphere
    radius = scene.radius(sphere)
    if height is None:
        height = task.notes.get(f"tip_height_{tip}", run.config.alignment.h0)
    below = radius - height
    rho = math.sqrt(max(radius * radius - below * below, 0.0))
    x, y, z = scene.centre(sphere)
    pressed = task.notes.get(f"tip_offset_{tip}", rho)
    offset = min(pressed, rho)
    x -= APPROACH[tip] * offset
    z -= below
    resting = scene.resting(exclude=sphere).items()
    distance = run.config.pick_place.release_distance
    least = rho + PART_MARGIN

    def margins(sigmas: float) -> list:
        return [(centre, other, PART_MARGIN + sigmas * scene.horizontal_sigma(name, t))
                for name, (centre, other) in resting]

    def along_y(others) -> tuple[float, float]:
        runs = {side: _free_run(lambda along, side=side: clearance(
            x, y + side * along, y + side * along, z, others), distance,
            _near((x, y, z), 1, side, others))
            for side in (default, -default)}
        direction = -default if runs[-default] > runs[default] else default
        return direction, runs[direction]

    others = margins(PART_SIGMAS)
    direction, free = along_y(others)
    if free >= least or not others:
        return 1, direction, max(least, min(distance, free))
    back, bend = -APPROACH[tip], rho - offset
    apex = x + back * bend
    out = radius - rho + PART_MARGIN
    free_x = _free_run(lambda along: clearance(apex + back * along, y, y, z, others), out,
                       _near((apex, y, z), 0, back, others))
    if free_x < out:
        for sigmas in NARROWER:
            direction, free = along_y(margins(sigmas))
            if free >= least:
                return 1, direction, max(least, min(distance, free))
    return 0, back, bend + max(min(out, free_x), PART_STEP)


def start_setpoint(run: RunContext, actuator: str, reading: Reading) -> list[float]:
    """The set-point (m) a parting move of ``actuator`` starts from.

    The motorized stage is jogged by hand as well (the jog box: the operator brings Tip I
    closer before an alignment), which moves it without a command of the supervisor's, so
    its last set-point may be stale; a move from it would first send the tip back there
    (bench pyramid seed 31: 1.2 µm along −x at the stage's speed, Tip I sweeping through
    sphere 3 at 4.4 µm above the glass). A closed-loop stage whose readback lies further
    than its resolution from its set-point on any axis starts from its readback; otherwise,
    and for the open-loop piezotube (no readback), from its set-point.
    """
    setpoint = list(run.setpoints[actuator])
    readback = getattr(reading, actuator, None) if actuator != "piezotube" else None
    if readback is None:
        return setpoint
    resolution = getattr(run.config.stages, actuator).resolution
    if any(abs(a - b) > resolution for a, b in zip(readback, setpoint, strict=True)):
        return list(readback)
    return setpoint


def _free_run(clear, distance: float, near) -> float:
    """How far (m, at most ``distance``) a path goes before ``clear(along)`` (m) turns
    negative, checked every ``PART_STEP`` (at most ``MAX_STEPS`` checks), less one step.

    ``near``: the stretches ``(from, to)`` (m along the path) outside which ``clear`` is
    certainly positive (``_near``). Only the checks in them (widened by a step each way) are
    made: the same checks at the same points as checking every step, and the same answer,
    for a few instead of hundreds (a release's entry, ≈ 200 µs of a 4 kHz tick's 250)."""
    steps = min(max(1, math.ceil(distance / PART_STEP)), MAX_STEPS)
    per = distance / steps
    for first, last in _windows(near, per, steps):
        for step in range(first, last + 1):
            along = distance * step / steps
            if clear(along) < 0.0:
                return along - PART_STEP
    return distance


def _windows(near, per: float, steps: int) -> list[tuple[int, int]]:
    """The steps (1 … ``steps``, ``per`` m apart) within a step of the stretches ``near``,
    as ascending disjoint ranges ``(first, last)``; all of them if a stretch is not finite
    or the steps are not apart (a path of no length)."""
    ranges = []
    for low, high in near:
        if not (math.isfinite(low) and math.isfinite(high) and per > 0.0):
            return [(1, steps)]
        first, last = max(1, math.floor(low / per) - 1), min(steps, math.ceil(high / per) + 1)
        if first <= last:
            ranges.append((first, last))
    ranges.sort()
    merged: list[tuple[int, int]] = []
    for first, last in ranges:
        if merged and first <= merged[-1][1] + 1:
            merged[-1] = (merged[-1][0], max(merged[-1][1], last))
        else:
            merged.append((first, last))
    return merged


NEAR_SLACK = 1e-9
"""Relative widening of a neighbour's reach in ``_near`` (rounding is ≈ 1e-16 of it)."""


def _near(start, axis: int, direction: float, others) -> list[tuple[float, float]]:
    """The stretches ``(from, to)`` (m along the path) of the path from ``start`` (x, y, z;
    m) along ``axis`` (0 x, 1 y) in ``direction`` (±1) where ``clearance`` to ``others``
    (``((cx, cy, cz), radius, margin)`` each) may be negative: where the path passes within a
    neighbour's radius plus margin of its centre, widened by ``NEAR_SLACK`` of that reach."""
    stretches = []
    for centre, radius, margin in others:
        reach = radius + margin
        across = sum((centre[i] - start[i]) ** 2 for i in range(3) if i != axis)
        inside = reach * reach * (1.0 + NEAR_SLACK) - across
        if not math.isfinite(inside):
            return [(-math.inf, math.inf)]
        if inside > 0.0:
            half = math.sqrt(inside) + NEAR_SLACK * abs(reach)
            middle = direction * (centre[axis] - start[axis])
            stretches.append((middle - half, middle + half))
    return stretches


class Part:
    """Move the leaf's tip away from the sphere along y (``release_path``), then settle,
    then confirm the parting by a measurement, then lower the tip onto the glass.

    The set-point alone proves nothing (the piezotube is open loop: a frozen tube takes
    every command and moves not at all), so the tip's own force must show it has let go:
    ``pick_place.samples`` consecutive readings within ``pick_place.lost_force`` of zero
    (the free cantilever) or below ``LET_GO_SHARE`` of the tip's grip force (a tip snapped
    onto the glass on its way out), by the end of the motion and its settling, or at the
    latest ``settle_time`` later; otherwise it raises ``RigFault``.

    The parted tip then goes down at ``release_speed`` (``lowering``) until its force leaves
    half of ``lost_force`` for ``samples`` readings: it snapped onto the glass by its own
    adhesion (SPEC §4 (v)) and is held there, bent (vi). Then, or at the end of the descent
    with no glass met, it fires ``parted`` (the last tip to part marks the task ``placed``).
    """

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.run = run
        config = run.config.pick_place
        setpoint = start_setpoint(run, spec.actuator, reading)
        axis, direction, distance = release_path(run, spec.tip, reading.t,
                                                 contact_height(run, spec.tip, reading))
        target = setpoint[axis] + direction * distance
        self.settle = run.config.alignment.settle_time
        self.speed = config.release_speed
        self.motion = AxisMove(setpoint, axis, target, self.speed, self.settle)
        self.descent = lowering(run, spec.tip, reading)
        self.lower: AxisMove | None = None
        self.marks = spec.tip == "I"
        self.tip, self.actuator = spec.tip, spec.actuator
        self.limit, self.level = config.lost_force, Level(config.samples)
        grip = run.task.grip[0 if spec.tip == "I" else 1]
        self.let_go = max(self.limit, LET_GO_SHARE * abs(grip)) if math.isfinite(grip) \
            else self.limit
        self.glass = Level(config.samples)
        self.waited = 0.0

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        force = sig.force_II if self.tip == "II" else sig.force_I
        if self.lower is not None:
            return self._lower(force, cmd, dt)
        free = self.level(-self.let_go < force < self.let_go)
        if not self.motion.advance(cmd, dt):
            return None
        if not free:
            self.waited += dt
            if self.waited > self.settle:
                raise RigFault(
                    f"Tip {self.tip} still presses on sphere {self.run.task.task.sphere} after "
                    f"parting: its force is {force * 1e9:.0f} nN, not within "
                    f"±{self.let_go * 1e9:.0f} nN of the free cantilever (the {self.actuator} "
                    "did not follow its set-point)")
            return None
        if self.descent <= 0.0:
            return self._parted()
        setpoint = list(self.motion.setpoint)
        self.lower = AxisMove(setpoint, 2, setpoint[2] - self.descent, self.speed, 0.0)
        return None

    def _lower(self, force: float, cmd: Command, dt: float) -> str | None:
        """One tick of the descent onto the glass; ``parted`` once touched or at its end."""
        if self.glass(abs(force) > 0.5 * self.limit):
            cmd.setpoint[:] = self.lower.setpoint
            return self._parted()
        return self._parted() if self.lower.advance(cmd, dt) else None

    def _parted(self) -> str:
        if self.marks:
            self.run.task.outcome = "placed"
        return "parted"
