"""A push towards a target relative to other spheres seeks the touch past it
(``detectors.push.pushed``, ``push.overtravel``), and says so when it feels none.

Driven with explicit readings as tests/test_push_touch.py: Tip I advances at 0.5 µm/s, the
sphere rolling ahead at a steady amplitude with 2 nm rms noise a sample. The estimate puts
sphere 2 ``SHORT`` nearer than it is (bench pyramid seeds 21 and 39: the target 147 and
192 nm short of the true touch, ≈ 2–3 σ of the target's σ), so the estimated target lies
short of the true touch.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.automations.push import BackOff
from dualtip.plugins.detectors.push import pushed
from dualtip.supervisor.estimation.scene import SceneEstimate
from dualtip.supervisor.estimation.target_spread import target_sigma
from dualtip.supervisor.inputs.protocol import Push, Scene
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.machine.hierarchy import new_task_contexts
from dualtip.supervisor.registry import build_registry
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.run import RunOptions, prepare, summarise
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.signals import Signals

ROOT = Path(__file__).resolve().parents[1]
RIG = load_model(RigConfig, ROOT / "config" / "rig.yaml")
R = 2.5e-6
GAP = 20e-9
"""m: the task's gap between the surfaces."""
S2_X = 6.5e-6
"""m: sphere 2's estimated x, on sphere 3's line (y 0): head-on."""
S2_SIGMA = 60e-9
"""m: the σ of sphere 2's estimated x."""
SPEED = 0.5e-6
LEVEL = 86.4e-9
"""m: the amplitude while the sphere rolls ahead (bench pyramid seeds 21, 39)."""
SPEC = LeafSpec("push", "push", actuator="nanostage", axes="xy", photodiode="I", tip="I",
                detectors=("pushed",))


def pushing() -> RunContext:
    """s3 at 0 pushed along +x to touch s2 (estimated at ``S2_X`` ± ``S2_SIGMA``)."""
    scene = SceneEstimate.from_map(Scene.model_validate({"spheres": [
        {"id": "s3", "position": [0.0, 0.0], "radius": R},
        {"id": "s2", "position": [S2_X, 0.0], "radius": R}]}), RIG.scene_estimate)
    scene.measure("s3", 0.0, "alignment", x=(0.0, 5e-9), y=(0.0, 5e-9), radius=(R, 5e-9))
    scene.measure("s2", 0.0, "placement", x=(S2_X, S2_SIGMA), y=(0.0, 5e-9), radius=(R, 5e-9))
    task = Push(kind="push", sphere="s3", target={"touching": ["s2"], "gap": GAP})
    run = RunContext(config=RIG, registry=build_registry(), setpoints={},
                     tasks=new_task_contexts([task], RIG.couplings, 150e-9), scene=scene)
    context = run.task
    context.target = (S2_X - 2 * R - GAP, 0.0, R)
    context.frames["I"] = (0.0, 0.0)
    context.free_amplitude["I"] = 400e-9
    return run


def ahead(amplitude: float) -> float:
    """m: the sphere's centre beyond the tip at ``amplitude`` (no curve: the gap is it)."""
    below = R - RIG.alignment.h0
    return math.sqrt((R + amplitude) ** 2 - below * below)


def push(run: RunContext, touch: float | None, felt, seed: int = 0):
    """Feed the detector 1 kHz readings, the tip advancing at ``SPEED``; the sphere's centre
    rolls ``ahead(LEVEL)`` beyond it until it reaches ``touch`` (None: never), then the
    amplitude is ``felt(past)`` (m; ``past`` the tip's advance since, m). Returns the tip's
    advance past the touch (or the sphere's centre without one) when ``pushed`` fired."""
    check = pushed(SPEC, run)
    rng = np.random.default_rng(seed)
    for k in range(8000):
        t = k * 1e-3
        centre = SPEED * t
        past = centre - touch if touch is not None else -1.0
        amplitude = (LEVEL if past < 0.0 else felt(past)) + rng.normal(0.0, 2e-9)
        tip = centre - ahead(LEVEL)
        reading = Reading(t=t, nanostage=[-tip, 0.0, 0.0])
        if check(reading, Signals(t=t, amplitude=amplitude)) == "pushed":
            return past if touch is not None else centre
    return None


def backed_outcome(run: RunContext) -> str:
    """The task's outcome once ``back_off`` has withdrawn the tip."""
    run.setpoints["nanostage"] = [0.0, 0.0, 0.0]
    back = BackOff(SPEC, run, Reading(t=0.0))
    for _ in range(20000):
        if back(Reading(t=0.0), Signals(), Command(), 1e-3) == "backed":
            return run.task.outcome
    raise AssertionError("never backed off")


def test_the_target_s_sigma_is_its_neighbours_propagated():
    run = pushing()
    sigma = target_sigma(run.task.task, run.scene, 0.0)
    # x of s2 moves the touch one for one; the two radii (5 nm each) and y (head-on) little
    assert sigma == pytest.approx(math.hypot(S2_SIGMA, 5e-9, 5e-9, 5e-9), rel=0.05)


def test_a_jam_two_sigma_past_the_target_ends_the_push_at_the_touch():
    run = pushing()
    target = run.task.target[0]
    touch = target + 2 * S2_SIGMA  # the true touch, 2 σ past the estimated target

    def jammed(past: float) -> float:  # the sphere stops, the tip presses in
        return max(LEVEL - past, 5e-9)

    stopped = push(run, touch, jammed)
    assert stopped is not None and 0.0 <= stopped < 20e-9, "within 20 nm of the jam"
    notes = run.task.notes
    assert notes["push_touched"] is True
    assert "push_untouched" not in notes
    assert notes["push_past_target"] == pytest.approx(2 * S2_SIGMA, abs=25e-9)
    x, y, _ = run.scene.centre("s3")
    assert x == pytest.approx(touch, abs=25e-9)  # where it was felt to stop
    assert y == 0.0
    assert backed_outcome(run) == "pushed"


def test_an_oblique_touch_is_felt_from_the_deeper_press_of_its_slide():
    """Met obliquely the sphere slides round the other: the tip presses only 1.6 nm deeper
    (bench pyramid seed 39, sphere 1 at 58°: 86.4 → 84.8 nm in 25-sample means)."""
    run = pushing()
    touch = run.task.target[0] + 2 * S2_SIGMA
    stopped = push(run, touch, lambda past: LEVEL - 1.6e-9)
    assert stopped is not None and 0.0 <= stopped < 100e-9, "within 100 nm of the touch"
    assert run.task.notes["push_touched"] is True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_steady_roll_stops_at_the_bound_and_says_so(seed):
    run = pushing()
    target = run.task.target[0]
    bound = RIG.push.overtravel * target_sigma(run.task.task, run.scene, 0.0)
    assert bound < RIG.push.overtravel_limit
    stopped = push(run, None, None, seed)
    assert stopped == pytest.approx(target + bound, abs=20e-9)
    notes = run.task.notes
    assert notes["push_touched"] is False
    assert notes["push_untouched"] == (f"no touch felt {bound * 1e9:.0f} nm past the target "
                                       "(4 σ of it, at most 500 nm)")
    assert backed_outcome(run) == "untouched"


def test_an_absolute_target_is_not_pushed_past():
    run = pushing()
    run.task.task = Push(kind="push", sphere="s3", target=[1.5e-6, 0.0])
    run.task.target = (1.5e-6, 0.0, R)
    stopped = push(run, None, None)
    assert stopped == pytest.approx(1.5e-6, abs=20e-9)
    assert "push_untouched" not in run.task.notes


UNTOUCHED = """\
name: push short of a touch
rig: {root}/config/rig.yaml
sim: {root}/config/sim.yaml
seed: 1
# The truth on the map, the target 200 nm short of touching s2 (its gap), and an overtravel
# of 10 nm: the push ends untouched.
sim_overrides: {{map_error: {{position: 0 um, radius: 0 um}}}}
rig_overrides: {{push: {{overtravel_limit: 10 nm}}}}
scene:
  spheres:
    - {{id: s1, position: [0 um, 0 um], radius: 2.5 um}}
    - {{id: s2, position: [6 um, 0 um], radius: 2.5 um}}
tasks:
  - kind: push
    sphere: s1
    target: {{touching: s2, gap: 200 nm}}
"""


def test_a_run_whose_push_feels_no_touch_is_not_ok_and_says_why(tmp_path):
    path = tmp_path / "untouched.yaml"
    path.write_text(UNTOUCHED.format(root=ROOT))
    run = prepare(RunOptions(protocol=path, max_time=60.0))
    run.loop.run()
    summary = summarise(run)
    assert summary["final_state"] == "done"
    (task,) = summary["tasks"]
    assert task["outcome"] == "untouched"
    assert task["reason"] == "no touch felt 10 nm past the target (4 σ of it, at most 10 nm)"
    assert task["error_nm"] < 60.0, "it stopped at its bound, by its gap target"
    assert summary["ok"] is False
    assert summary["reason"].startswith(
        "untouched: s1 (no touch felt 10 nm past the target (4 σ of it, at most 10 nm); ")
