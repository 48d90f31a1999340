"""A push towards a relative target slows once its followed centre is within ``push.seek``
of the target's σ of it: the screen asks to push slowly (leaf ``push.seek``), the simulated
operator reads it and slows to ``SEEK_SPEED``, and an oblique touch's small amplitude step is
felt over less slide (bench pyramid --seed 1's 100034).

Driven as tests/test_push_overtravel.py (1 kHz readings, 2 nm rms amplitude noise), the tip
advancing at the operator's push speed until the detector fires ``seek``, then at its seek
speed (the operator obeying the screen); and once through the simulator.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from dualtip.plugins.detectors.push import pushed
from dualtip.plugins.sim.operator.push import PUSH_SPEED, SEEK_SPEED, Push, Seek
from dualtip.supervisor.estimation.target_spread import target_sigma
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.run import RunOptions, prepare, summarise
from dualtip.supervisor.tick.signals import Signals
from test_push_overtravel import LEVEL, RIG, S2_SIGMA, SPEC, ahead, pushing

ROOT = Path(__file__).resolve().parents[1]
SEEK = LeafSpec("seek", "seek", actuator="nanostage", axes="xy", photodiode="I", tip="I",
                detectors=("pushed",))
STEP = 1.2e-9
"""m: the oblique touch's amplitude step (the slide's deeper press at ≈ 76° from head-on)."""


def oblique_push(seed: int, slows: bool):
    """The true touch 1 σ of the target past it, met obliquely (the amplitude ``STEP`` lower
    from there); the tip at ``PUSH_SPEED``, at ``SEEK_SPEED`` after ``seek`` if ``slows``.
    Returns (the followed centre past the touch when ``pushed`` fired, m; where ``seek``
    fired, m from the target; the task's notes)."""
    run = pushing()
    target = run.task.target[0]
    touch = target + S2_SIGMA
    check = pushed(SPEC, run)
    rng = np.random.default_rng(seed)
    centre, speed, seek_at = 0.0, PUSH_SPEED, None
    for k in range(30000):
        t = k * 1e-3
        amplitude = (LEVEL if centre < touch else LEVEL - STEP) + rng.normal(0.0, 2e-9)
        reading = Reading(t=t, nanostage=[ahead(LEVEL) - centre, 0.0, 0.0])
        event = check(reading, Signals(t=t, amplitude=amplitude))
        if event == "seek":
            seek_at = centre - target
            if slows:
                assert pushed(SEEK, run) is check, "the seek goes on with the push's check"
                speed = SEEK_SPEED
        elif event == "pushed":
            return centre - touch, seek_at, run.task.notes
        centre += speed * 1e-3
    raise AssertionError("never pushed")


def test_seek_fires_once_within_one_sigma_of_the_target():
    run = pushing()
    sigma = target_sigma(run.task.task, run.scene, 0.0)
    _, seek_at, _ = oblique_push(0, True)
    assert RIG.push.seek == 1.0
    # windows of 10 samples at 0.5 µm/s: 5 nm of centre each
    assert -sigma <= seek_at < -sigma + 10e-9


@pytest.mark.parametrize("seed", range(5))
def test_an_oblique_touch_is_felt_over_less_slide_when_the_seek_is_slow(seed):
    slid, _, notes = oblique_push(seed, True)
    assert notes["push_touched"] is True
    assert 0.0 <= slid < 30e-9, "felt within 30 nm of slide"
    fast, _, fast_notes = oblique_push(seed, False)
    assert fast_notes["push_touched"] is True
    assert fast >= 45e-9, "the same noise at the push's speed: felt after ≥ 45 nm of slide"


def test_the_simulated_operator_slows_where_the_screen_asks_it_to():
    op = SimpleNamespace(intent=[1e-3, 2e-3, 0.0], hand=[0.9e-3, 2.1e-3, 0.0], alpha_d=5e-4)
    seek = Seek()
    seek.start(op)
    assert op.intent[0] == 1e-3, "the lean on the sphere is kept"
    seek.step(op, 1e-3)
    assert op.intent[0] - 1e-3 == pytest.approx(SEEK_SPEED * 1e-3 / 5e-4)
    assert op.intent[1] == 2.1e-3
    assert Seek.speed == SEEK_SPEED == Push.speed / 5


TOUCHING = """\
name: push to a touch
rig: {root}/config/rig.yaml
sim: {root}/config/sim.yaml
seed: 1
sim_overrides: {{map_error: {{position: 0 um, radius: 0 um}}}}
scene:
  spheres:
    - {{id: s1, position: [0 um, 0 um], radius: 2.5 um}}
    - {{id: s2, position: [6.5 um, 0 um], radius: 2.5 um}}
tasks:
  - kind: push
    sphere: s1
    target: {{touching: s2, gap: 20 nm}}
"""


def test_the_simulated_push_seeks_its_touch_slowly(tmp_path):
    path = tmp_path / "touching.yaml"
    path.write_text(TOUCHING.format(root=ROOT))
    run = prepare(RunOptions(protocol=path, max_time=60.0))
    sup = run.supervisor
    stage: dict[str, list] = {"push": [], "seek": []}

    def observe(reading, sig, handle, cmd):
        leaf = sup.state.rpartition(".")[2]
        if leaf in stage:
            stage[leaf].append((reading.t, reading.nanostage[0]))

    run.loop.observers.append(observe)
    run.loop.run()
    summary = summarise(run)
    leaves = [dest for _, _, _, dest in run.events]
    assert leaves.index("task1.push.push") < leaves.index("task1.push.seek") < leaves.index(
        "task1.push.back")
    (task,) = summary["tasks"]
    assert task["outcome"] == "pushed" and task["error_nm"] < 60.0

    def speed(rows):  # the tip moves +x as the stage moves −x
        (t0, x0), (t1, x1) = rows[0], rows[-1]
        return (x0 - x1) / (t1 - t0)

    reaction = 0.3  # s: config/sim.yaml's reaction time, the hand held meanwhile
    # the last second of the push: rolling (its start is the lean onto the sphere)
    pushing_rows = [r for r in stage["push"] if r[0] > stage["push"][-1][0] - 1.0]
    seeking_rows = [r for r in stage["seek"] if r[0] > stage["seek"][0][0] + reaction + 0.1]
    assert speed(pushing_rows) == pytest.approx(PUSH_SPEED, rel=0.2)
    assert speed(seeking_rows) == pytest.approx(SEEK_SPEED, rel=0.3)
