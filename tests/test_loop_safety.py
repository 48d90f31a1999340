"""The loop's fail-safe behaviour: interlocks before couplings, fault and pause holds, overruns."""

import itertools
import math

import pytest
from dualtip.supervisor.rig import Setup
from fakes import DRIVE, FakeClock, FakeConsole, FakeHaptic, FakeRig, finite, make_loop, spy_plan

NAN, INF = math.nan, math.inf
RAMP_TICKS = 50  # safety.fault_ramp 50 ms at 1 kHz


def setup_of(samples=(), *, first=None, commands=None, positions=(), costs=(),
             realtime=False) -> Setup:
    """Fakes whose ``samples`` are read by ticks 0, 1, …; ``first`` adds to the start reading.

    The loop's start reads the rig once and tick 0 uses that same sample.
    """
    clock = FakeClock(realtime)
    samples = list(samples)
    head = {**(first or {}), **((samples[0] if samples else None) or {})} or None
    return Setup(rig=FakeRig(clock, [head, *samples[1:]], costs), haptic=FakeHaptic(positions),
                 console=FakeConsole(commands), clock=clock)


def ticks(loop, n: int) -> None:
    """Run ``n`` ticks, advancing the fake clock by one period after each."""
    for _ in range(n):
        loop.tick()
        loop.setup.clock.t += loop.dt


@pytest.fixture
def spy(monkeypatch):
    spy_plan(monkeypatch)


BAD_SAMPLES = {
    "amplitude_I_nan": ({"amplitude_I": NAN}, "photodiode I amplitude"),
    "amplitude_II_inf": ({"amplitude_II": INF}, "photodiode II amplitude"),
    "deflection_I_-inf": ({"deflection_I": -INF}, "photodiode I deflection"),
    "deflection_II_nan": ({"deflection_II": NAN}, "photodiode II deflection"),
    "nanostage_nan": ({"nanostage": [0.0, NAN, 0.0]}, "nanostage readback"),
    "motorized_inf": ({"motorized": [INF, 0.0, 0.0]}, "motorized readback"),
    "time_nan": ({"t": NAN}, "time stamp"),
    "type_none": ({"amplitude_I": None}, "malformed"),
    "force_spike": ({"deflection_II": 10.0}, "force on Tip II"),
}


@pytest.mark.parametrize(("sample", "cause"), BAD_SAMPLES.values(), ids=BAD_SAMPLES.keys())
def test_bad_sample_never_reaches_a_coupling(spy, sample, cause):
    seen = []
    loop = make_loop(setup_of([None] * 10 + [sample]), seen=seen)
    loop.start()
    ticks(loop, 20)
    sup = loop.supervisor
    assert sup.state == "fault"
    assert cause in sup.fault_reason
    assert len(seen) == 10 * 3  # x, y, z couplings on the ten good ticks only
    assert all(finite(call) for call in seen)


def test_stale_sample_faults_after_stale_after(spy):
    seen = []
    frozen = [{"t": 0.009}] * 100  # the acquisition stops after tick 9 (t = 9 ms)
    loop = make_loop(setup_of([None] * 10 + frozen), seen=seen)
    loop.start()
    ticks(loop, 60)
    sup = loop.supervisor
    assert sup.state == "fault"
    assert "stale" in sup.fault_reason
    fault_t = sup.faults[0][0]
    assert fault_t == pytest.approx(0.009)  # the stale sample's own time stamp
    assert len(seen) // 3 == pytest.approx(30, abs=1)  # 9 ms + 20 ms stale_after


def test_fault_ramps_force_to_zero_and_holds_actuators(spy):
    outputs = [2.0, -1.0, 0.5] * 10
    setup = setup_of([None] * 10 + [{"amplitude_I": NAN}],
                     positions=[(i * 1e-3, 0.0, 0.0) for i in range(200)])
    loop = make_loop(setup, outputs=outputs)
    loop.start()
    ticks(loop, 10)
    moves_before = len(setup.rig.moves)
    ticks(loop, RAMP_TICKS)
    forces = setup.haptic.forces
    assert forces[9] == (2.0, -1.0, 0.5)
    ramp = [f[0] for f in forces[10:]]
    assert all(a > b for a, b in itertools.pairwise(ramp))
    assert ramp[0] < 2.0
    assert forces[-1] == (0.0, 0.0, 0.0)  # zero after fault_ramp, not before
    assert forces[-2] != (0.0, 0.0, 0.0)
    assert len(setup.rig.moves) == moves_before  # handle moves, actuators hold
    assert loop.supervisor.finished


@pytest.mark.parametrize(("command", "state"), [("reset", DRIVE), ("abort", "failed"),
                                                ("confirm", "fault"), ("resume", "fault")],
                         ids=["reset", "abort", "confirm", "resume"])
def test_only_an_operator_command_leaves_fault(spy, command, state):
    samples = [None] * 10 + [{"amplitude_I": NAN}, {"amplitude_I": 0.4}]
    loop = make_loop(setup_of(samples, commands={20: command}))
    loop.start()
    ticks(loop, 21)
    assert loop.supervisor.state == state


def test_reset_resumes_driving_after_the_ramp(spy):
    seen = []
    samples = [None] * 10 + [{"amplitude_I": NAN}, {"amplitude_I": 0.4}]
    setup = setup_of(samples, commands={70: "reset"})
    loop = make_loop(setup, seen=seen)
    loop.start()
    ticks(loop, 70)
    assert loop.supervisor.state == "fault" and loop.supervisor.finished
    ticks(loop, 10)
    assert loop.supervisor.state == DRIVE
    assert len(seen) == (10 + 9) * 3
    assert setup.rig.moves[-1][0] == "nanostage"


def test_pause_holds_and_resume_returns_to_the_leaf(spy):
    setup = setup_of(commands={5: "pause", 80: "resume"})
    loop = make_loop(setup, outputs=[1.0, 1.0, 1.0] * 6)
    loop.start()
    ticks(loop, 6)
    moves = len(setup.rig.moves)
    ticks(loop, 74)
    sup = loop.supervisor
    assert sup.state == "paused" and not sup.finished
    assert setup.haptic.forces[5 + RAMP_TICKS] == (0.0, 0.0, 0.0)
    assert len(setup.rig.moves) == moves
    ticks(loop, 1)
    assert sup.state == DRIVE
    ticks(loop, 1)
    assert len(setup.rig.moves) == moves + 1


@pytest.mark.parametrize("output", [None, "1 N", [1.0]], ids=["none", "str", "list"])
def test_coupling_returning_a_non_number_faults(spy, output):
    setup = setup_of()
    loop = make_loop(setup, outputs=[1.5, 0.0, 0.0] * 5 + [output])
    loop.start()
    ticks(loop, 6)
    sup = loop.supervisor
    assert sup.state == "fault"
    assert sup.fault_reason.startswith("coupling 'spy' (plugin 'tests', hook dualtip_couplings) "
                                       "returned ")
    assert sup.fault_reason.endswith("not a finite float (N) in task1.spy.drive")
    assert setup.haptic.forces[5][0] == pytest.approx(1.5 * (1 - 1 / RAMP_TICKS))


def test_bad_first_reading_faults_before_any_move(spy):
    setup = setup_of(first={"nanostage": [NAN, 0.0, 0.0]})
    loop = make_loop(setup)
    loop.start()
    ticks(loop, 3)
    assert loop.supervisor.state == "fault"
    assert setup.rig.moves == []


def test_a_non_finite_handle_at_start_faults_before_any_coupling(spy):
    seen = []
    setup = setup_of(positions=[(0.0, 0.0, INF), (0.0, 0.0, 0.0)])
    loop = make_loop(setup, seen=seen)
    loop.start()
    ticks(loop, 5)
    sup = loop.supervisor
    assert sup.state == "fault"
    assert sup.fault_reason.startswith("haptic handle position not finite")
    assert seen == []
    assert setup.rig.moves == []


UNSOUND_ENTRIES = {
    "handle_at_start": ({"positions": [(0.0, 0.0, INF), (0.0, 0.0, 0.0)]}, 0,
                        "haptic handle position not finite while task1.spy.drive"),
    "handle_at_reset": ({"positions": [(0.0, 0.0, 0.0)] * 2 + [(0.0, 0.0, INF), (0.0, 0.0, 0.0)],
                         "commands": {1: "reset"}}, 1,
                        "haptic handle position not finite while task1.spy.drive"),
    "reading_at_reset": ({"samples": [None, {"amplitude_I": NAN}], "commands": {1: "reset"}}, 1,
                         "photodiode dropout while task1.spy.drive was entered"),
}


@pytest.mark.parametrize(("fakes", "calls", "cause"), UNSOUND_ENTRIES.values(),
                         ids=UNSOUND_ENTRIES.keys())
def test_a_leaf_is_never_entered_on_an_unsound_handle_or_reading(spy, fakes, calls, cause):
    seen = []
    setup = setup_of(**fakes)
    loop = make_loop(setup, seen=seen)
    loop.start()
    ticks(loop, 5)
    sup = loop.supervisor
    assert sup.state == "fault"
    assert cause in sup.fault_reason
    assert len(seen) == 3 * calls  # x, y, z couplings on the sound ticks before it only
    assert all(finite(call) for call in seen)


def _run_with_costs(costs, max_time=0.3):
    setup = setup_of(costs=[0.0, *costs], realtime=True)  # the start reading costs nothing
    loop = make_loop(setup)
    loop.max_time = max_time
    stats = loop.run()
    return loop, stats


def test_isolated_overruns_are_counted_without_fault():
    slow, fast = 1.5e-3, 0.1e-3
    costs = ([slow, slow, fast, fast, fast] * 20)
    loop, stats = _run_with_costs(costs)
    assert stats.overruns == 3 * 20  # two slow ticks, then one tick still catching up
    assert stats.consecutive_overruns == 0
    assert loop.supervisor.state != "fault"


def test_consecutive_overruns_raise_a_fault():
    costs = [0.1e-3] * 9 + [1.5e-3] * 10  # the start sample is tick 0's: ticks 0-8 fast
    loop, stats = _run_with_costs(costs)
    sup = loop.supervisor
    assert sup.state == "fault" and sup.finished
    assert sup.fault_reason.startswith("5 consecutive overruns")
    assert sup.faults[0][0] == pytest.approx(0.01 + 4 * 1.5e-3, abs=1e-3)
    assert stats.last_force_N == (0.0, 0.0, 0.0)


def test_fault_while_paused_resets_to_the_paused_leaf(spy):
    samples = [None] * 10 + [{"amplitude_I": NAN}, {"amplitude_I": 0.4}]
    loop = make_loop(setup_of(samples, commands={5: "pause", 30: "reset"}))
    loop.start()
    ticks(loop, 11)
    sup = loop.supervisor
    assert sup.state == "fault" and "photodiode I" in sup.fault_reason
    ticks(loop, 20)
    assert sup.state == DRIVE


def test_fault_event_from_a_plugin_records_where_it_happened(spy):
    loop = make_loop(setup_of())
    loop.start()
    loop.supervisor.fire("fault")
    assert loop.supervisor.state == "fault"
    assert loop.supervisor.fault_reason == f"fault event in {DRIVE}"
