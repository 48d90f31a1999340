"""Properties: no stream of samples and no coupling output, however hostile, gives a haptic
force beyond the limit, a set-point outside travel or beyond a step, or lets a non-finite
sample reach a coupling. Bounded, derandomised examples keep CI fast and deterministic."""

import math

import numpy as np
import pytest
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.rig import ACTUATORS, Setup
from dualtip.supervisor.tick.context import Command
from dualtip.supervisor.tick.safety import HARD_FORCE_LIMIT, Safety
from fakes import FakeClock, FakeConsole, FakeHaptic, FakeRig, finite, make_loop, spy_plan
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

RIG = load_model(RigConfig, "config/rig.yaml")
LIMIT = min(RIG.safety.force_limit, HARD_FORCE_LIMIT)
CHANNELS = ("amplitude_I", "amplitude_II", "deflection_I", "deflection_II")
TICKS = 60
PROFILE = settings(max_examples=60, derandomize=True, deadline=None,
                   suppress_health_check=[HealthCheck.too_slow])

any_float = st.floats(allow_nan=True, allow_infinity=True)
hostile = st.one_of(
    any_float,
    st.floats(min_value=-1e300, max_value=1e300),
    st.none(),
    st.text(max_size=3),
    st.complex_numbers(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.just(np.array([1.0, 2.0])),
    st.builds(np.float64, any_float),
)
sample = st.one_of(
    st.none(),
    st.dictionaries(st.sampled_from(CHANNELS), st.one_of(any_float, st.floats(-1.0, 1.0)),
                    max_size=2),
    st.just({"t": 0.0}),  # a stale time stamp
)
handle = st.tuples(*[st.one_of(st.floats(-0.1, 0.1), any_float)] * 3)
command = st.sampled_from([None, "pause", "resume", "reset", "abort", "confirm"])


def bounds(actuator):
    stage = getattr(RIG.stages, actuator)
    return [t / 2 for t in stage.travel], stage.max_step


@PROFILE
@given(samples=st.lists(sample, max_size=TICKS), outputs=st.lists(hostile, max_size=3 * TICKS),
       handles=st.lists(handle, max_size=TICKS),
       commands=st.dictionaries(st.integers(0, TICKS), command, max_size=4))
def test_loop_never_exceeds_limits(samples, outputs, handles, commands):
    seen = []
    clock = FakeClock()
    rig, haptic = FakeRig(clock, samples), FakeHaptic(handles)
    with pytest.MonkeyPatch.context() as patch:
        spy_plan(patch)
        loop = make_loop(Setup(rig=rig, haptic=haptic, console=FakeConsole(commands),
                               clock=clock), outputs=outputs, seen=seen)
        loop.start()
        for _ in range(TICKS):
            loop.tick()
            clock.t += loop.dt
    assert all(finite(f) and max(map(abs, f)) <= LIMIT for f in haptic.forces)
    last = {name: [0.0, 0.0, 0.0] for name in ACTUATORS}
    for actuator, *point in rig.moves:
        half, step = bounds(actuator)
        assert finite(point)
        assert all(abs(p) <= h for p, h in zip(point, half, strict=True))
        assert all(abs(p - q) <= step * (1 + 1e-9) for p, q in zip(point, last[actuator],
                                                                    strict=True))
        last[actuator] = point
    assert all(finite(call) for call in seen)


@settings(max_examples=200, derandomize=True, deadline=None)
@given(force=st.lists(hostile, min_size=3, max_size=3),
       actuator=st.sampled_from([*ACTUATORS, "manual", None]),
       setpoint=st.lists(hostile, min_size=3, max_size=3),
       previous=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_safety_apply_bounds_any_command(force, actuator, setpoint, previous):
    cmd = Command(actuator=actuator, setpoint=list(setpoint), force=list(force))
    last = {name: [0.0, 0.0, 0.0] for name in ACTUATORS}
    if actuator in last:
        half, _ = bounds(actuator)
        last[actuator] = [p * h for p, h in zip(previous, half, strict=True)]
    Safety(RIG).apply(cmd, last)
    assert finite(cmd.force) and max(map(abs, cmd.force)) <= LIMIT
    if cmd.actuator is not None:
        half, step = bounds(cmd.actuator)
        assert finite(cmd.setpoint)
        for p, q, h in zip(cmd.setpoint, last[cmd.actuator], half, strict=True):
            assert abs(p) <= h
            assert abs(p - q) <= step * (1 + 1e-9)
    assert math.isfinite(sum(cmd.force))
