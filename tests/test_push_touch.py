"""A push stops where the tip feels its sphere touch another (``detectors.push.pushed``).

Driven directly with explicit readings: Tip I advances at 0.5 µm/s (the nanostage moving
the sample towards −x) with the sphere rolling ahead at a steady amplitude, 2 nm rms noise
per sample. bench pyramid seed 29: the estimated target lay 30 nm past the true touch;
pushed on to it, sphere 3 slid 287 nm sideways along sphere 2. The touch showed in the
amplitude (80.3 nm rolling, then 79.2, 78.6, 78.3, 77.3, 76.1 … nm per 10 samples) before
the target was reached.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.detectors.push import pushed
from dualtip.supervisor.estimation.scene import SceneEstimate
from dualtip.supervisor.inputs.protocol import Push, Scene
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.machine.hierarchy import new_task_contexts
from dualtip.supervisor.registry import build_registry
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

ROOT = Path(__file__).resolve().parents[1]
RIG = load_model(RigConfig, ROOT / "config" / "rig.yaml")
R = 2.5e-6
TARGET = 1.5e-6
"""m: the estimated target's x; the sphere starts at 0."""
SPEED = 0.5e-6
"""m/s: the tip's advance."""
LEVEL = 80.3e-9
"""m: the amplitude while the sphere rolls ahead of the tip."""
SPEC = LeafSpec("push", "push", actuator="nanostage", axes="xy", photodiode="I", tip="I",
                detectors=("pushed",))


def pushing() -> RunContext:
    """A push of s3 from (0, 0) towards an absolute target at ``TARGET`` along x."""
    scene = SceneEstimate.from_map(Scene.model_validate({"spheres": [
        {"id": "s3", "position": [0.0, 0.0], "radius": R}]}), RIG.scene_estimate)
    scene.measure("s3", 0.0, "alignment", x=(0.0, 5e-9), y=(0.0, 5e-9), radius=(R, 20e-9))
    task = Push(kind="push", sphere="s3", target=[TARGET, 0.0])
    run = RunContext(config=RIG, registry=build_registry(), setpoints={},
                     tasks=new_task_contexts([task], RIG.couplings, 150e-9), scene=scene)
    context = run.task
    context.target = (TARGET, 0.0, R)
    context.frames["I"] = (0.0, 0.0)
    context.free_amplitude["I"] = 400e-9
    return run


def ahead(amplitude: float) -> float:
    """m: the sphere's centre beyond the tip at ``amplitude`` (no curve: the gap is it)."""
    below = R - RIG.alignment.h0
    return math.sqrt((R + amplitude) ** 2 - below * below)


def push_until(run: RunContext, amplitude_at, seed: int = 0, duration: float = 4.0):
    """Feed the detector 1 kHz readings while the sphere's true centre advances at ``SPEED``
    from 0 (``amplitude_at(x)``: the amplitude with the centre at ``x``, m, noise added).
    Returns the true centre x when ``pushed`` fired, or None."""
    check = pushed(SPEC, run)
    rng = np.random.default_rng(seed)
    for k in range(int(duration * 1000)):
        t = k * 1e-3
        x = SPEED * t
        amplitude = amplitude_at(x) + rng.normal(0.0, 2e-9)
        tip = x - ahead(LEVEL)
        reading = Reading(t=t, amplitude_I=0.0, nanostage=[-tip, 0.0, 0.0])
        if check(reading, Signals(t=t, amplitude=amplitude)) == "pushed":
            return x
    return None


def test_a_touch_felt_before_the_target_stops_the_push_there():
    run = pushing()
    touch = 1.2e-6
    fall = (79.2, 78.6, 78.3, 77.3, 76.1, 76.8, 76.5, 74.8, 76.5, 76.9)

    def amplitude_at(x: float) -> float:
        if x < touch:
            return LEVEL
        window = int((x - touch) / (SPEED * 10e-3))
        return fall[min(window, len(fall) - 1)] * 1e-9

    stopped = push_until(run, amplitude_at)
    assert stopped is not None
    assert touch < stopped < touch + 50e-9, "stopped within 50 nm of the touch"
    assert run.task.notes["push_touched"] is True
    x, y, _ = run.scene.centre("s3")
    assert x == pytest.approx(stopped, abs=30e-9)  # where it was followed to, not the target
    assert y == 0.0  # on its line: the tip felt it stop


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_steady_roll_runs_to_the_target(seed):
    run = pushing()
    stopped = push_until(run, lambda x: LEVEL, seed)
    assert stopped == pytest.approx(TARGET, abs=20e-9)
    assert run.task.notes["push_touched"] is False


def test_the_tip_leaning_in_before_the_sphere_rolls_is_no_touch():
    """The push starts with the amplitude falling from the alignment's contact to the
    rolling level while the sphere does not move yet (then the followed centre stands)."""
    run = pushing()
    check = pushed(SPEC, run)
    rng = np.random.default_rng(4)
    fired = None
    for k in range(4000):
        t = k * 1e-3
        leaning = min(t / 0.5, 1.0)
        amplitude = 110e-9 - leaning * (110e-9 - LEVEL) + rng.normal(0.0, 2e-9)
        x = max(t - 0.5, 0.0) * SPEED
        tip = x - ahead(amplitude) if t < 0.5 else x - ahead(LEVEL)
        reading = Reading(t=t, nanostage=[-tip, 0.0, 0.0])
        if check(reading, Signals(t=t, amplitude=amplitude)) == "pushed":
            fired = x
            break
    assert fired == pytest.approx(TARGET, abs=20e-9)
