"""Issue 14, bench pyramid seeds 10, 20, 32, 41: the lift in ``pickplace.AB`` either finds
the pull-off or ends at once with a reason, never idles to the phase timeout.

Those four trials were each a large sphere of low adhesion (R 2.76–3.05 µm, W drawn
−35…−49 %): the slide at pull-off tightened the grip by 0.8–0.9 of the pull, so the force
rose by 80–130 nN in one sample while falling 30–40 nN a sample before it, under the jump
detector's 100 nN on its 2 ms window. The sphere was lifted, but the supervisor never
latched ``z_PO``, Eq. 10's push ran the stage to its −5 µm end and the run waited 300 s.
AB's detectors are built here from the registry as the leaf builds them and fed sample by
sample, the simulated world (the test's scene) stepped with explicit ``dt``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from dualtip.plugins.phases.pickplace import PICKPLACE
from dualtip.supervisor.registry import build_registry
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext, TaskContext
from dualtip.supervisor.tick.faults import RigFault
from dualtip.supervisor.tick.signals import Signals
from pickplace_fixtures import aligned_world, configs

DT = 1e-3
GRIP = 1.2e-6
"""N: the summed grip the simulated operator squeezes to (F0 ≈ −1.2 µN)."""
RUNAWAY = 35e-9
"""m a tick: the stage's speed while Eq. 10's push carries the hand (seed 10: 30–40 nm)."""


def ab_leaf() -> tuple[RunContext, list]:
    """A run's context at the start of AB (assist) and AB's detectors as the leaf builds them."""
    rig, _ = configs()
    registry = build_registry()
    task = TaskContext(index=0, task=SimpleNamespace(sphere="s1", feedback="assist",
                                                    kind="pick_place"),
                       couplings=rig.couplings)
    run = RunContext(config=rig, registry=registry, tasks=[task], scene=None,
                     setpoints={"nanostage": [0.0] * 3, "piezotube": [0.0] * 3,
                                "motorized": [0.0] * 3})
    spec = PICKPLACE.leaf("AB")
    return run, [registry.get("detectors", name)(spec, run) for name in spec.detectors]


def first_event(checks, reading: Reading, sig: Signals) -> str | None:
    for check in checks:
        event = check(reading, sig)
        if event is not None:
            return event
    return None


def squeeze_to(world, grip: float) -> None:
    """Drive Tip II along −x until the summed force reaches ``−grip`` (the operator's grasp)."""
    x = 0.0
    while world.force["I"] + world.force["II"] > -grip:
        x -= 0.25e-9
        world.piezotube.command(x, 0.0, 0.0)
        world.step(DT)
    for _ in range(20):
        world.step(DT)


@pytest.mark.parametrize(("radius", "work"), [
    pytest.param(2.5e-6, 0.07, id="published-R2.5-W"),
    pytest.param(3.0e-6, 0.035, id="large-R3.0-W-50%"),
])
def test_the_pull_off_is_found_however_small_its_jump(radius, work):
    """The sim's pull-off is detected within 10 ms and ``z_PO`` latched within 40 nm of
    the height where it happened, whether the force jumps by most of the pull (the published
    sphere) or only by ≈ 80 nN (a large weak one: the force stops following the lift)."""
    world = aligned_world(work=work, seed=2, radius=radius)
    squeeze_to(world, GRIP)
    run, checks = ab_leaf()
    task = run.task
    task.grip_offset = world.force["I"] + world.force["II"]
    task.pickup = tuple(world.nanostage.position)
    sig, rng = Signals(grip_offset=task.grip_offset), np.random.default_rng(4)
    z, event, truth, jump = task.pickup[2], None, None, 0.0
    for _ in range(3000):
        z -= RUNAWAY
        world.nanostage.command(0.0, 0.0, z)
        before = world.force["I"] + world.force["II"]
        world.step(DT)
        reading = Reading(t=world.t, nanostage=list(world.nanostage.position))
        if truth is None and world.grip.pulled_off:
            truth = (world.t, task.pickup[2] - reading.nanostage[2])
            jump = world.force["I"] + world.force["II"] - before
        sig.t = world.t
        sig.force_I = world.force["I"] + rng.normal(0.0, 1e-9)
        sig.force_II = world.force["II"] + rng.normal(0.0, 1e-9)
        sig.force = sig.force_I + sig.force_II
        event = first_event(checks, reading, sig)
        if event is not None:
            break
    assert truth is not None, "the simulated sphere never pulled off"
    if radius > 2.5e-6:
        assert jump < run.config.pick_place.pull_off_jump  # the case the jump alone misses
    assert event == "pulloff"
    assert 0.0 <= world.t - truth[0] <= 10e-3
    assert abs(task.pull_off_height - truth[1]) < 40e-9
    assert task.notes["F_res"] < 0.0  # the slid grip's residual, carried


def attached_lift(run, checks, readback):
    """Lift at 20 nm a tick from the pick-up at 0 with the sphere still adhering (the pull
    grows 0.3 N/m with the lift, never breaking); ``readback(setpoint)`` is the stage's
    answer. Returns the time of the first event or fault, and the event or the fault."""
    task = run.task
    task.grip_offset, task.pickup = -GRIP, (0.0, 0.0, 0.0)
    sig = Signals(grip_offset=-GRIP)
    low = -run.config.stages.nanostage.travel[2] / 2
    setpoint = run.setpoints["nanostage"]
    for tick in range(1, 1000):
        setpoint[2] = max(low, setpoint[2] - 20e-9)  # the safety's clamp at the travel end
        z = readback(setpoint[2])
        sig.t = tick * DT
        sig.force_I = sig.force_II = 0.5 * (-GRIP + 0.3 * z)
        sig.force = sig.force_I + sig.force_II
        try:
            event = first_event(checks, Reading(t=sig.t, nanostage=[0.0, 0.0, z]), sig)
        except RigFault as fault:
            return sig.t, fault
        if event is not None:
            return sig.t, event
    return None, None


def test_the_travel_end_without_pull_off_fails_the_task_at_once():
    """At −5 µm (250 ticks) the sphere still adheres: the lift ends within 5 ms with the
    reason, the task's outcome says why, not 300 s later as a timeout."""
    run, checks = ab_leaf()
    t, outcome = attached_lift(run, checks, lambda setpoint: setpoint)
    assert isinstance(outcome, RigFault)
    assert 0.250 <= t <= 0.255
    message = str(outcome)
    assert message.startswith("no pull-off within the nanostage's travel")
    assert "-5.000 µm" in message and "F_ao − F0 = -1500 nN" in message
    assert run.task.outcome == "not lifted"


def test_a_stage_that_stops_following_fails_the_lift():
    """The readback stops at −2 µm while the set-point goes on down: after 0.1 s more than
    0.5 µm behind, the lift ends with the reason (no progress), long before the travel end."""
    run, checks = ab_leaf()
    t, outcome = attached_lift(run, checks, lambda setpoint: max(setpoint, -2e-6))
    assert isinstance(outcome, RigFault)
    assert 0.200 < t < 0.300
    assert "not following" in str(outcome) and "-2.000 µm" in str(outcome)
    assert run.task.outcome == "not lifted"


def test_a_reset_at_the_travel_end_lets_the_sphere_be_lowered_back():
    """Re-entered at −5 µm (a reset), AB does not fault again at once: the operator lowers
    the sphere back by 1 µm; lifted to the end again, the lift ends with the reason."""
    run, checks = ab_leaf()
    task = run.task
    task.grip_offset, task.pickup = -GRIP, (0.0, 0.0, 0.0)
    sig = Signals(grip_offset=-GRIP, force=-GRIP - 1.5e-6)
    path = np.concatenate([np.linspace(-5e-6, -4e-6, 50), np.linspace(-4e-6, -5e-6, 50)])
    faults = []
    for tick, z in enumerate(path.tolist()):
        sig.t = tick * DT
        run.setpoints["nanostage"][2] = z
        try:
            first_event(checks, Reading(t=sig.t, nanostage=[0.0, 0.0, z]), sig)
        except RigFault as fault:
            faults.append((tick, str(fault)))
    assert [tick for tick, _ in faults] == [99]
    assert "at the end of its travel" in faults[0][1]
