"""Event sources of grasp, pick-and-place and release (SPEC §2 steps 4–6, Table III).

Each factory builds a ``check(reading, signals) -> event | None`` on leaf entry; the
thresholds are the rig configuration's ``pick_place`` section. ``signals.force`` is
``F_ao = F_I + F_II`` (Eq. 8), ``signals.grip_offset`` is ``F0`` and ``signals.tip_*`` the
sphere's displacement since grasp (m).
"""

from __future__ import annotations

import math

from dualtip.supervisor.estimation import measurements
from dualtip.supervisor.events.jump import JumpDetector
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.faults import RigFault
from dualtip.supervisor.tick.signals import NAN, Signals

__all__ = ["Level"]


class Level:
    """True after ``samples`` consecutive True conditions (debounces a noisy threshold)."""

    __slots__ = ("_count", "samples")

    def __init__(self, samples: int):
        self.samples = samples
        self._count = 0

    def __call__(self, condition: bool) -> bool:
        self._count = self._count + 1 if condition else 0
        return self._count >= self.samples


def _level(run: RunContext) -> Level:
    return Level(run.config.pick_place.samples)


def lift(spec: LeafSpec, run: RunContext):
    """A → AB: the pull has begun, ``F_ao`` is ``lift_force`` below ``F0``."""
    margin, level = run.config.pick_place.lift_force, _level(run)

    def check(reading: Reading, sig: Signals) -> str | None:
        return "lift" if level(sig.force < sig.grip_offset - margin) else None

    return check


def pulloff(spec: LeafSpec, run: RunContext):
    """AB → BC: ``F_ao`` jumps up, or stops following the lift; ``z_PO`` is latched (task
    and signals).

    ``z_PO`` is the sphere's height where the pull peaked: the nanostage readback (relative
    to the pick-up position) at the least ``F_ao`` of the samples the jump detector looked
    at. The detection itself comes a few samples after the break, and the handle, freed
    by the break (and thrown up by Eq. 10's push in assist), carries the stage tens of nm
    on meanwhile: the height at detection would latch ``z_PO`` that much late.

    The jump is the pull released less the grip the slide tightens (SPEC §4 (ii)): on a
    large sphere of low adhesion the slid contacts sit where its section widens fast and
    the jump shrinks to ≈ 10 % of the pull (bench pyramid seeds 10, 20, 32, 41: 80–130 nN in
    one sample, the window's earlier sample still falling 30–40 nN), under ``pull_off_jump``.
    What no pull-off hides is that the force stops following the stage: a sphere still
    adhering pulls harder with every nm of lift (the compliant chain, ≈ 1.2 N/m in the
    published trace), a detached one does not. So the pull-off is also detected once the
    sphere has been lifted ``pull_off_stall`` above the deepest pull (the least ``F_ao``
    so far, renewed only by a sample ``STALL_MARGIN`` below it: noise never renews it) with
    no deeper one; ``z_PO`` is that deepest pull's height. The jump, faster, goes first.

    A task with a ``transport_height`` ``H`` (m above the pick-up height) gets its transport
    spring here, from the residual force measured at that sample (the jump has happened:
    ``F_res = F_ao − F0``, the grip's bend the sphere keeps while carried): Eq. 10 balances at
    ``z_D − z_PO = α_f·|F_res|/k_z``, so ``k_z = α_f·|F_res|/(H − z_PO)``, clamped to
    ``pick_place.k_z_range`` (N/m; a height at or below ``z_PO`` gets the stiffest). It is
    latched as ``transport_stiffness`` (task and signals) and noted (``k_z``). ``F_res`` is
    noted for every task (the press the placing stop relieves on a layer, ``vertical_stop``).
    """
    config = run.config.pick_place
    window = round(config.pull_off_window / run.dt)
    jump = JumpDetector(config.pull_off_jump, window)
    span = max(1, window) + jump.confirm + 1
    forces, heights, index = [math.inf] * span, [NAN] * span, [0]
    stall = config.pull_off_stall
    deepest = [math.inf, NAN]
    """The deepest pull so far: F_ao (N) and the sphere's height there (m)."""
    task = run.task
    height = getattr(task.task, "transport_height", None)
    alpha_f = task.couplings.alpha_f_assist
    low, high = config.k_z_range

    def check(reading: Reading, sig: Signals) -> str | None:
        i = index[0]
        force = sig.force
        z = task.pickup[2] - reading.nanostage[2] if task.pickup else sig.tip_z
        forces[i], heights[i] = force, z
        index[0] = (i + 1) % span
        if jump(force):
            z_po = heights[forces.index(min(forces))]
        elif force < deepest[0] - STALL_MARGIN:
            deepest[0], deepest[1] = force, z
            return None
        elif z - deepest[1] >= stall:
            z_po = deepest[1]
        else:
            return None
        task.pull_off_height = sig.pull_off_height = z_po
        residual = sig.force - sig.grip_offset
        task.notes["F_res"] = residual
        if height is not None:
            rise = height - z_po
            k_z = high if rise <= 0.0 else min(max(alpha_f * abs(residual) / rise, low), high)
            task.transport_stiffness = sig.transport_stiffness = k_z
            task.notes["k_z"] = k_z
        return "pulloff"

    return check


STALL_MARGIN = 10e-9
"""N: a sample renews the deepest pull only this far below it, 7 × the summed force's noise
(≈ 1.4 nN rms); an adhering sphere's pull deepens by it every ≈ 8 nm of lift."""


def lift_limit(spec: LeafSpec, run: RunContext):
    """AB: the lift cannot go on, and no pull-off came; fail the task at once.

    The nanostage lowers the substrate to lift (SPEC §1); its readback within
    ``LIMIT_REACH`` of the lower end of its z travel, or more than ``STALL_LAG`` short of
    its set-point in the lift direction for ``STALL_TIME`` (it no longer follows), leaves
    the sphere adhering with no more lift to give. Nothing the supervisor can do from here
    brings the pull-off nearer: the stage travel a pull-off takes is the pull over the
    chain's stiffness (cantilevers and contacts), which a harder squeeze does not change
    (docs/method.md §8). Raises ``RigFault`` with the reason (the loop faults and holds:
    the force ramped off the hand, the stage held), instead of idling to the phase
    timeout; the task's outcome is ``not lifted``. The travel end counts once the stage has
    been off it in this visit: after a reset there the operator may lower the sphere back.
    """
    low = -0.5 * run.config.stages.nanostage.travel[2]
    setpoint = run.setpoints["nanostage"]
    task = run.task
    behind, armed = [0.0], [False]
    """s the readback has lagged its set-point by more than STALL_LAG; whether it has been
    off the travel end in this visit (a reset at the end lets the sphere be lowered back)."""

    def check(reading: Reading, sig: Signals) -> str | None:
        z = reading.nanostage[2]
        behind[0] = behind[0] + run.dt if z - setpoint[2] > STALL_LAG else 0.0
        at_end = z <= low + LIMIT_REACH
        armed[0] = armed[0] or not at_end
        if not (at_end and armed[0]) and behind[0] < STALL_TIME:
            return None
        task.outcome = "not lifted"
        below = task.pickup[2] - z if task.pickup else NAN
        if at_end:
            where, why = "at the end of its travel", "beyond the lift the travel allows"
        else:
            where = f"not following its set-point {setpoint[2] * 1e6:.3f} µm"
            why = "and the stage gives no more lift"
        raise RigFault(
            f"no pull-off within the nanostage's travel: the stage at {z * 1e6:.3f} µm "
            f"({where}, {below * 1e6:.3f} µm below the pick-up), F_ao − F0 = "
            f"{(sig.force - sig.grip_offset) * 1e9:.0f} nN: adhesion to the substrate holds "
            f"sphere {task.task.sphere} {why}; reset, then lower it back, or abort")

    return check


LIMIT_REACH = 5e-9
"""m: a readback this close to the end of the nanostage's travel is at it (its noise
≈ 0.1 nm; the safety clamps the set-point there)."""
STALL_LAG = 0.5e-6
"""m: the closed-loop nanostage settles in ≈ 5 ms, so it trails a 50 nm/tick set-point by
≈ 0.25 µm at most; twice that behind, it is not following."""
STALL_TIME = 0.1
"""s the readback must stay ``STALL_LAG`` behind before the lift is given up (20 settling
times)."""


def detached(spec: LeafSpec, run: RunContext):
    """BC → CD: the sphere is ``detach_margin`` above ``z_PO``."""
    margin = run.config.pick_place.detach_margin

    def check(reading: Reading, sig: Signals) -> str | None:
        return "detached" if sig.tip_z > sig.pull_off_height + margin else None

    return check


def transport(spec: LeafSpec, run: RunContext):
    """CD → D: the sphere has travelled ``transport_start`` horizontally since leaf entry."""
    distance = run.config.pick_place.transport_start
    start = [NAN, NAN]

    def check(reading: Reading, sig: Signals) -> str | None:
        if start[0] != start[0]:
            start[0], start[1] = sig.tip_x, sig.tip_y
        travelled = math.hypot(sig.tip_x - start[0], sig.tip_y - start[1])
        return "transport" if travelled > distance else None

    return check


def placing(spec: LeafSpec, run: RunContext):
    """D → DE: placing begins, the sphere ``place_drop`` below its transport height.

    Assist: below ``z_D`` (Table III D–E: ``z_D > z > z_PO``, the operator pushes against a
    growing repulsion), Eq. 10's balance ``z_D = z_PO + α_f·|F_res|/k_z`` from the residual
    noted at pull-off and the task's ``k_z``. The highest point would not do: the pull-off's
    push throws the hand above ``z_D`` and it settles back onto it (by 0.13 µm at a residual
    of half a 1 µN pull-off), which is transport, not placing. Feel (no spring, no ``z_D``):
    below the highest point of the transport.
    """
    drop = run.config.pick_place.place_drop
    task = run.task
    top = [-math.inf]
    if getattr(task.task, "feedback", "assist") == "assist" and "F_res" in task.notes:
        stiffness = task.transport_stiffness
        k_z = task.couplings.k_z if stiffness != stiffness else stiffness
        if k_z > 0.0:
            top[0] = (task.pull_off_height
                      + task.couplings.alpha_f_assist * abs(task.notes["F_res"]) / k_z)

    def check(reading: Reading, sig: Signals) -> str | None:
        z = sig.tip_z
        if z > top[0] and not assist:
            top[0] = z
        return "placing" if z < top[0] - drop else None

    assist = top[0] > -math.inf
    return check


def back(spec: LeafSpec, run: RunContext):
    """DE → E: the sphere is back at ``z_PO``."""

    def check(reading: Reading, sig: Signals) -> str | None:
        return "back" if sig.tip_z <= sig.pull_off_height else None

    return check


def descend(spec: LeafSpec, run: RunContext):
    """E → EF: the sphere goes on down, ``detach_margin`` below ``z_PO``."""
    margin = run.config.pick_place.detach_margin

    def check(reading: Reading, sig: Signals) -> str | None:
        return "descend" if sig.tip_z < sig.pull_off_height - margin else None

    return check


def placed(spec: LeafSpec, run: RunContext):
    """→ F: on the substrate the force is back at ``F0`` (within ``contact_tolerance``).

    Latches the vertical stop (``task.vertical_stop``, the nanostage z, m) where ``F_ao``
    crossed ``F0``: interpolated on the readback between the last sample below
    ``F0 − contact_tolerance`` and the first at or above it (at most ``STOP_REACH`` steps
    on, which bounds the noise a slow crossing would amplify). The debounce and the stage's
    lag carry the stage on past that point; leaf F (``vertical_stop``) returns it there, so
    the sphere ends pressed by no more than the noise and the drift beyond ``F0``. The scene
    estimate then fixes the sphere where it was carried to (``measurements.placed``).
    """
    tolerance, level = run.config.pick_place.contact_tolerance, _level(run)
    task = run.task
    below = [NAN, NAN]
    """The last sample below the tolerance: F_ao (N), nanostage z readback (m)."""
    crossing = [NAN]

    def check(reading: Reading, sig: Signals) -> str | None:
        force, z = sig.force, reading.nanostage[2]
        met = force >= sig.grip_offset - tolerance
        if not met:
            below[0], below[1] = force, z
            crossing[0] = NAN
        elif crossing[0] != crossing[0]:
            crossing[0] = _crossing(below, force, z, sig.grip_offset)
        if not level(met):
            return None
        task.vertical_stop = crossing[0]
        measurements.placed(run, reading.nanostage, sig.t)
        return "placed"

    return check


STOP_REACH = 3.0
"""The vertical stop extrapolates the last step towards ``F0`` by at most this many steps."""


def _crossing(below: list[float], force: float, z: float, offset: float) -> float:
    """Nanostage z (m) where the force line through ``below`` and ``(force, z)`` meets
    ``offset``; ``z`` itself when there is no earlier sample or the force did not rise."""
    rise = force - below[0]
    if below[0] != below[0] or rise <= 0.0:
        return z
    share = min(max((offset - below[0]) / rise, 0.0), STOP_REACH)
    return below[1] + share * (z - below[1])


def lost(spec: LeafSpec, run: RunContext):
    """Both tip forces back at ≈ 0: the sphere slipped out (A … D).

    Marks the task ``lost`` and forgets the pick-up position, so that re-alignment runs in
    the nanostage's own frame again, and the alignments' contact points, fits and grasp
    lines (they measured the sphere where it was: kept, they would mix with the new
    exploration's points and no fit would take); the scene estimate puts the sphere where
    it was carried to, within about its radius (``measurements.lost``).
    """
    limit, level = run.config.pick_place.lost_force, _level(run)
    task = run.task

    def check(reading: Reading, sig: Signals) -> str | None:
        if not level(abs(sig.force_I) < limit and abs(sig.force_II) < limit):
            return None
        task.outcome = "lost"
        task.pickup = None
        for measured in (task.collectors, task.fits, task.grasp_line, task.contact_points,
                         task.contacts):
            measured.clear()
        measurements.lost(run, reading.nanostage, sig.t)
        return "lost"

    return check
