"""What a plugin does at run time faults into the hold in the same tick, naming the plugin and
its hook (issue 16 item 2): raising anything, returning a non-finite or non-float value,
writing into the signals or a measurement."""

import math
from collections import deque

import numpy as np
import pytest
from dualtip.supervisor.machine.groups import TASK_GROUPS, GroupSpec, LeafSpec
from dualtip.supervisor.registry import Provided
from dualtip.supervisor.rig import Setup
from dualtip.supervisor.run import RunOptions, prepare, summarise
from fakes import PROTOCOL, FakeClock, FakeConsole, FakeHaptic, FakeRig, _loaded, make_loop

LEAF = "task1.hostile.drive"
FAULT_TICK = 5
RAMP_TICKS = 50


class Law:
    """A coupling: 1 N until tick ``FAULT_TICK``, then ``act(signals)`` decides."""

    def __init__(self, act):
        self.act, self.calls = act, 0

    def __call__(self, sig, dt):
        self.calls += 1
        return 1.0 if self.calls <= FAULT_TICK else self.act(sig)

    def reset(self):
        """Nothing to forget."""


class Unprintable(Exception):
    def __str__(self):
        raise RuntimeError("no message")


def _raise(exc):
    def act(*_):
        raise exc

    return act


def _write(name, value):
    def act(sig, *_):
        setattr(sig, name, value)
        return 0.0

    return act


def _write_signals(name, value):
    def act(reading, sig):
        setattr(sig, name, value)

    return act


def plan(monkeypatch, *, coupling=None, detector=None, automation=None):
    """One leaf driving the nanostage: ``coupling`` on x (else 1 N), ``detector`` and
    ``automation`` as ``act(reading, sig)`` from tick ``FAULT_TICK`` (else nothing)."""
    _, registry = _loaded()
    law = Law(coupling or (lambda sig: 1.0))
    calls = [0]

    def later(act):
        def call(reading, sig, *rest):
            calls[0] += 1
            return act(reading, sig) if act and calls[0] > FAULT_TICK else None

        return call

    leaf = LeafSpec("drive", "drive", actuator="nanostage", axes="xyz", photodiode="I",
                    tip="I", couplings=(("x", "law"),),
                    detectors=("probe",) if detector else (),
                    automation="mover" if automation else None)
    spec = GroupSpec(name="hostile", leaves=(leaf,), transitions=())
    for kind, name, factory in (("phase_groups", "hostile", spec),
                                ("couplings", "law", lambda params, axis: law),
                                ("detectors", "probe", lambda spec, run: later(detector)),
                                ("automations", "mover",
                                 lambda spec, run, reading: later(automation))):
        monkeypatch.setitem(registry.provided[kind], name, Provided(factory, "hostile_lab"))
    monkeypatch.setitem(TASK_GROUPS, "pick_place", ("hostile",))


def run_ticks(n=FAULT_TICK + 3):
    clock = FakeClock()
    setup = Setup(rig=FakeRig(clock), haptic=FakeHaptic(), console=FakeConsole(), clock=clock)
    loop = make_loop(setup)
    loop.start()
    for _ in range(n):
        loop.tick()
        clock.t += loop.dt
    return loop, setup


def assert_faulted_in_tick(loop, setup, who):
    sup = loop.supervisor
    assert sup.state == "fault"
    assert sup.fault_reason.startswith(who)
    assert sup.fault_reason.endswith(f"in {LEAF}")
    assert sup.faults[0][0] == pytest.approx(FAULT_TICK * loop.dt)  # the tick it happened
    forces = setup.haptic.forces
    assert forces[FAULT_TICK - 1][0] == 1.0
    assert forces[FAULT_TICK][0] == pytest.approx(1.0 - 1 / RAMP_TICKS)  # ramp from this tick
    assert len(setup.rig.moves) == FAULT_TICK  # no set-point from the faulting tick on


COUPLING = "coupling 'law' (plugin 'hostile_lab', hook dualtip_couplings)"
RETURNS = {
    "nan": math.nan, "inf": math.inf, "-inf": -math.inf, "complex": 1j, "none": None,
    "int": 1, "bool": True, "str": "0.5", "array": np.array([0.1, 0.2]),
    "numpy_nan": np.float64("nan"), "list": [0.0],
}


@pytest.mark.parametrize("value", RETURNS.values(), ids=RETURNS.keys())
def test_a_coupling_returning_no_finite_float_faults_in_the_same_tick(monkeypatch, value):
    plan(monkeypatch, coupling=lambda sig: value)
    loop, setup = run_ticks()
    assert_faulted_in_tick(loop, setup, f"{COUPLING} returned ")
    assert "not a finite float (N)" in loop.supervisor.fault_reason
    assert loop.safety.clamps == {}  # faulted, not zeroed and carried on


def test_a_coupling_returning_a_numpy_float_is_accepted(monkeypatch):
    plan(monkeypatch, coupling=lambda sig: np.float64(0.25))
    loop, setup = run_ticks()
    assert loop.supervisor.state == LEAF
    assert setup.haptic.forces[-1] == (0.25, 0.0, 0.0)


RAISES = {
    "SystemExit_0": SystemExit(0), "KeyboardInterrupt": KeyboardInterrupt(),
    "GeneratorExit": GeneratorExit(), "ValueError": ValueError("bad law"),
    "unprintable": Unprintable(),
}


@pytest.mark.parametrize("exc", RAISES.values(), ids=RAISES.keys())
def test_a_coupling_raising_anything_faults_in_the_same_tick(monkeypatch, exc):
    plan(monkeypatch, coupling=_raise(exc))
    loop, setup = run_ticks()
    assert_faulted_in_tick(loop, setup, f"{COUPLING} raised {type(exc).__name__}")


@pytest.mark.parametrize("field", ["force_I", "amplitude", "grasp_line", "t"])
def test_a_coupling_sees_read_only_signals(monkeypatch, field):
    plan(monkeypatch, coupling=_write(field, 1e9))
    loop, setup = run_ticks()
    assert_faulted_in_tick(loop, setup, f"{COUPLING} raised AttributeError: signals are "
                                        f"read-only for a coupling (it set {field!r})")
    assert loop.signals.force_I != 1e9


DETECTOR = "detector 'probe' (plugin 'hostile_lab', hook dualtip_detectors)"
AUTOMATION = "automation 'mover' (plugin 'hostile_lab', hook dualtip_automations)"
MISDEEDS = {
    "raises_SystemExit": (_raise(SystemExit(0)), "raised SystemExit: 0"),
    "returns_a_number": (lambda reading, sig: 5, "returned 5, not an event name or None"),
    "returns_a_list": (lambda reading, sig: ["lost"], "returned ['lost'], not an event"),
    "writes_force_I": (_write_signals("force_I", 1e9),
                       "changed the measured signal(s) force_I"),
    "writes_nan_amplitude": (_write_signals("amplitude_I", math.nan),
                             "changed the measured signal(s) amplitude_I"),
}


@pytest.mark.parametrize(("act", "what"), MISDEEDS.values(), ids=MISDEEDS.keys())
@pytest.mark.parametrize("kind", ["detector", "automation"])
def test_a_detector_or_automation_misbehaving_faults_in_the_same_tick(monkeypatch, kind, act,
                                                                      what):
    plan(monkeypatch, **{kind: act})
    loop, _ = run_ticks()
    who = DETECTOR if kind == "detector" else AUTOMATION
    sup = loop.supervisor
    assert sup.state == "fault"
    assert sup.fault_reason.startswith(f"{who} {what}")
    assert sup.faults[0][0] == pytest.approx(FAULT_TICK * loop.dt)


def test_a_factory_raising_at_the_leafs_entry_faults(monkeypatch):
    plan(monkeypatch)
    _, registry = _loaded()

    def broken(params, axis):
        raise SystemExit(3)

    monkeypatch.setitem(registry.provided["couplings"], "law", Provided(broken, "hostile_lab"))
    loop, setup = run_ticks(3)
    sup = loop.supervisor
    assert sup.state == "fault"
    assert sup.fault_reason == (f"{COUPLING} raised SystemExit: 3 while {LEAF} was entered")
    assert setup.rig.moves == []


def test_system_exit_from_a_shipped_phase_ends_the_run_in_fault_not_exit_0(monkeypatch):
    """The issue's case: a plugin raising SystemExit(0) made dualtip exit 0 silently."""
    run = prepare(RunOptions(protocol=PROTOCOL, max_time=30.0))
    real = run.registry.provided["couplings"]["amplitude_x"]
    calls = deque(range(500))

    def quitting(params, axis):
        law = real.factory(params, axis)

        def call(sig, dt):
            if not calls:
                raise SystemExit(0)
            calls.popleft()
            return law(sig, dt)

        call.reset = law.reset
        return call

    monkeypatch.setitem(run.registry.provided["couplings"], "amplitude_x",
                        Provided(quitting, real.source))
    run.loop.run()
    summary = summarise(run)
    assert summary["ok"] is False and summary["final_state"] == "fault"
    assert summary["fault"].startswith("coupling 'amplitude_x' (plugin 'couplings', hook "
                                       "dualtip_couplings) raised SystemExit: 0 in "
                                       "task1.alignI.")
    assert summary["last_force_N"] == [0.0, 0.0, 0.0]
