"""Fuzzed plugins (issue 16 item 7): hypothesis-generated couplings, detectors and
automations that return anything, raise anything or write into what they were given.
Properties: nothing escapes the loop (no traceback), the haptic force never leaves ±3 N nor
is non-finite, a misbehaving plugin ends in the hold (the force ramped to zero, no set-point
after it), and the run stops with zero force. Bounded: 80 derandomised examples."""

import gc
import itertools
import math

import numpy as np
import pytest
from dualtip.supervisor.machine.groups import TASK_GROUPS, GroupSpec, LeafSpec
from dualtip.supervisor.registry import Provided
from dualtip.supervisor.rig import Setup
from dualtip.supervisor.tick.safety import HARD_FORCE_LIMIT
from fakes import FakeClock, FakeConsole, FakeHaptic, FakeRig, _loaded, finite, make_loop
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

TICKS = 40
RAMP_TICKS = 50

returns = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-5.0, 5.0), st.none(),
    st.integers(-3, 3), st.complex_numbers(), st.text(max_size=4),
    st.just(np.array([0.5, 0.5])), st.builds(np.float64, st.floats(-2.0, 2.0)),
    st.sampled_from(["lost", "fault", "confirm", "again", "nonsense"]), st.just(["x"]),
)
raises = st.sampled_from([SystemExit(0), SystemExit(1), KeyboardInterrupt(), GeneratorExit(),
                          ValueError("v"), ZeroDivisionError(), MemoryError(),
                          RecursionError(), StopIteration()])
writes = st.tuples(st.sampled_from(["force_I", "force_II", "amplitude_I", "force", "t",
                                    "amplitude", "grasp_line"]),
                   st.sampled_from([1e9, math.nan, -math.inf, None]))
act = st.one_of(st.tuples(st.just("return"), returns), st.tuples(st.just("raise"), raises),
                st.tuples(st.just("write"), writes))
script = st.lists(st.tuples(st.integers(0, TICKS - 1), act), max_size=3)


class Scripted:
    """Does ``acts[tick]`` on its tick, else returns ``calm``."""

    def __init__(self, acts, calm):
        self.acts, self.calm, self.calls = dict(acts), calm, 0

    def __call__(self, *args):
        tick, self.calls = self.calls, self.calls + 1
        kind, what = self.acts.get(tick, ("return", self.calm))
        if kind == "raise":
            raise what
        if kind == "write":
            setattr(args[1] if len(args) > 2 else args[0], *what)
            return self.calm
        return what

    def reset(self):
        """Nothing to forget."""


def _plan(patch, coupling, detector, automation):
    _, registry = _loaded()
    leaf = LeafSpec("drive", "drive", actuator="nanostage", axes="xyz", photodiode="I",
                    tip="I", couplings=(("x", "law"),), detectors=("probe",),
                    automation="mover" if automation is not None else None)
    for kind, name, value in (
            ("phase_groups", "fuzz", GroupSpec("fuzz", (leaf,), ())),
            ("couplings", "law", lambda params, axis: coupling),
            ("detectors", "probe", lambda spec, run: detector),
            ("automations", "mover", lambda spec, run, reading: automation)):
        patch.setitem(registry.provided[kind], name, Provided(value, "fuzz"))
    patch.setitem(TASK_GROUPS, "pick_place", ("fuzz",))


@settings(max_examples=80, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(couplings=script, detectors=script, automations=script, drive=st.booleans())
def test_no_plugin_behaviour_escapes_the_clamp_or_the_hold(couplings, detectors, automations,
                                                           drive):
    clock = FakeClock()
    rig, haptic = FakeRig(clock), FakeHaptic()
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(gc, "collect", lambda: 0)  # the loop's one collection: ms on this heap
        _plan(patch, Scripted(couplings, 1.0), Scripted(detectors, None),
              Scripted(automations, None) if drive else None)
        loop = make_loop(Setup(rig=rig, haptic=haptic, console=FakeConsole(), clock=clock))
        loop.max_time = TICKS * loop.dt
        stats = loop.run()  # must not raise, whatever the plugins did
    sup = loop.supervisor
    assert all(finite(f) and max(map(abs, f)) <= HARD_FORCE_LIMIT for f in haptic.forces)
    assert haptic.forces[-1] == (0.0, 0.0, 0.0) and stats.last_force_N == (0.0, 0.0, 0.0)
    if sup.faults:
        t_fault = sup.faults[0][0]
        fault_tick = round(t_fault / loop.dt)
        assert sup.fault_reason.startswith(("coupling 'law' (plugin 'fuzz'",
                                            "detector 'probe' (plugin 'fuzz'",
                                            "automation 'mover' (plugin 'fuzz'",
                                            "fault event in"))
        # nothing written from the faulting tick on (a "fault" event fires after its tick)
        assert len(rig.moves) <= fault_tick + sup.fault_reason.startswith("fault event")
        ramp = [abs(f[0]) for f in haptic.forces[fault_tick:fault_tick + RAMP_TICKS]]
        assert all(a >= b for a, b in itertools.pairwise(ramp))
    assert loop.ending in (None, "time limit reached")
