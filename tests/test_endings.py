"""One ending for every path (issue 16 item 3): abort, quit, the time limit, a signal, an
exception anywhere — the haptic force ramps to zero over ``safety.fault_ramp`` with the
actuators held, and the summary gives the true reason."""

import itertools
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from dualtip.supervisor.records.hdf5 import load
from dualtip.supervisor.rig import Setup
from dualtip.supervisor.tick.ending import RunEnded
from fakes import FakeClock, FakeConsole, FakeHaptic, FakeRig, make_loop, spy_plan

ROOT = Path(__file__).resolve().parents[1]
RAMP_TICKS = 50  # safety.fault_ramp 50 ms at 1 kHz
PUSH = 1.2  # N on x: the force the spy coupling renders every tick


class Clock(FakeClock):
    """A fake clock that runs ``at(t)`` between ticks (the stepper's and a signal's place)."""

    def __init__(self, at=None):
        super().__init__()
        self.at = at

    def wait_until(self, t):
        super().wait_until(t)
        if self.at is not None:
            self.at(t)


class BrokenRig(FakeRig):
    def __init__(self, clock, fail_at):
        super().__init__(clock)
        self.reads, self.fail_at = 0, fail_at

    def read(self):
        self.reads += 1
        if self.reads == self.fail_at:
            raise OSError("DAQ gone")
        return super().read()


def spy_loop(monkeypatch, *, commands=None, at=None, rig=None, max_time=5.0):
    spy_plan(monkeypatch)
    clock = Clock(at)
    setup = Setup(rig=rig(clock) if rig else FakeRig(clock), haptic=FakeHaptic(),
                  console=FakeConsole(commands), clock=clock)
    loop = make_loop(setup, outputs=[PUSH, 0.0, 0.0] * 100_000)
    loop.max_time = max_time
    return loop, setup


def assert_ramped(setup, loop, moves_at_end):
    forces = [f[0] for f in setup.haptic.forces]
    start = forces.index(0.0, 1)  # the first zero after the push
    ramp = forces[start - RAMP_TICKS + 1:start]
    assert forces[start - RAMP_TICKS] == PUSH
    assert all(a > b for a, b in itertools.pairwise([PUSH, *ramp, 0.0]))
    assert ramp[0] == pytest.approx(PUSH * (1 - 1 / RAMP_TICKS))
    assert set(forces[start:]) == {0.0}
    assert loop.stats.last_force_N == (0.0, 0.0, 0.0)
    assert loop.stats.ramp_ticks == RAMP_TICKS  # the last writes zero
    assert len(setup.rig.moves) == moves_at_end  # no set-point once the ending began
    assert setup.rig.stopped == 1


def test_abort_ramps_the_force_instead_of_dropping_it(monkeypatch):
    loop, setup = spy_loop(monkeypatch, commands={20: "abort"})
    loop.run()
    assert loop.supervisor.state == "failed"
    assert loop.ending is None
    assert_ramped(setup, loop, 21)


def test_the_time_limit_ramps_and_says_so(monkeypatch):
    loop, setup = spy_loop(monkeypatch, max_time=0.03)
    loop.run()
    assert loop.ending == "time limit reached"
    assert loop.supervisor.state == "task1.spy.drive"
    assert_ramped(setup, loop, 30)


def test_an_ending_between_ticks_ramps_with_its_reason(monkeypatch):
    """What the stepper's quit and end of input, and a signal between ticks, raise."""

    def quit_at(t):
        if abs(t - 0.012) < 1e-9:
            raise RunEnded("quit by the operator")

    loop, setup = spy_loop(monkeypatch, at=quit_at)
    loop.run()
    assert loop.ending == "quit by the operator"
    assert_ramped(setup, loop, 12)


def test_a_signal_during_a_tick_ends_the_run_after_that_tick(monkeypatch):
    def terminate_at(t):
        if abs(t - 0.015) < 1e-9:
            os.kill(os.getpid(), signal.SIGTERM)  # delivered between ticks: ends at once

    loop, setup = spy_loop(monkeypatch, at=terminate_at)
    previous = signal.getsignal(signal.SIGTERM)
    loop.run()
    assert loop.ending == "terminated"
    assert_ramped(setup, loop, 15)
    assert signal.getsignal(signal.SIGTERM) is previous


def test_a_request_inside_a_tick_waits_for_the_tick_to_end(monkeypatch):
    loop, setup = spy_loop(monkeypatch)
    loop.observers.append(lambda *_: loop.request_end("hung up")
                          if setup.clock.t >= 0.01 else None)
    loop.run()
    assert loop.ending == "hung up"
    assert_ramped(setup, loop, 11)


def test_an_exception_anywhere_ramps_and_is_the_reason(monkeypatch):
    loop, setup = spy_loop(monkeypatch, rig=lambda clock: BrokenRig(clock, fail_at=26))
    loop.run()
    assert loop.ending == "OSError: DAQ gone (the run stopped in task1.spy.drive)"
    assert_ramped(setup, loop, 25)


def test_a_travel_limit_fault_writes_no_set_point_in_its_tick(monkeypatch):
    """``fail()`` used to come before ``rig.move``: the faulting tick still moved."""
    from dualtip.supervisor.machine.groups import TASK_GROUPS, GroupSpec, LeafSpec
    from dualtip.supervisor.registry import Provided
    from fakes import _loaded

    def runaway(spec, run, reading):
        def drive(reading, sig, cmd, dt):
            cmd.setpoint[0] = run.setpoints["nanostage"][0] + 40e-9
            return None

        return drive

    _, registry = _loaded()
    leaf = LeafSpec("run", "run", actuator="nanostage", photodiode="I", tip="I",
                    automation="runaway")
    monkeypatch.setitem(registry.provided["phase_groups"], "away",
                        Provided(GroupSpec("away", (leaf,), ()), "tests"))
    monkeypatch.setitem(registry.provided["automations"], "runaway", Provided(runaway, "tests"))
    monkeypatch.setitem(TASK_GROUPS, "pick_place", ("away",))
    clock = FakeClock()
    setup = Setup(rig=FakeRig(clock), haptic=FakeHaptic(), console=FakeConsole(), clock=clock)
    loop = make_loop(setup)
    loop.run()
    sup = loop.supervisor
    assert sup.state == "fault" and "travel limit" in sup.fault_reason
    half = loop.supervisor.run.config.stages.nanostage.travel[0] / 2
    assert all(x < half for _, x, _, _ in setup.rig.moves)  # the clamped one was not written


SIGTERM_PLUGIN = '''
import sys
from dualtip.supervisor.hookspecs import hookimpl


@hookimpl
def dualtip_state_entered(state, event, t):
    if state == "task1.alignI.contact":
        print("in contact", file=sys.stderr, flush=True)
        sys.stdin.readline()  # wait here, inside the tick, until the test has signalled
'''


@pytest.mark.skipif(not hasattr(signal, "SIGTERM"), reason="needs POSIX signals")
def test_kill_term_ramps_the_force_to_zero_and_says_terminated(tmp_path):
    """The issue's must-show: ``kill -TERM`` of a run, at Tip I's full contact (≈ 1 N on x)."""
    plugin = tmp_path / "wait_in_contact.py"
    plugin.write_text(SIGTERM_PLUGIN)
    record = tmp_path / "run.h5"
    process = subprocess.Popen(
        [sys.executable, "-m", "dualtip.supervisor.cli.main", "run",
         str(ROOT / "protocols" / "pick_place.yaml"), "--json", "--plugin", str(plugin),
         "--record", str(record)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        cwd=ROOT)
    try:
        assert process.stderr.readline().strip() == "in contact"
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate("go on\n", timeout=60)  # the tick goes on, then ends
    finally:
        process.kill()
    assert process.returncode == 128 + signal.SIGTERM, err
    summary = json.loads(out.splitlines()[-1])
    assert summary["reason"] == "terminated"
    assert summary["final_state"] == "task1.alignI.contact"
    assert summary["last_force_N"] == [0.0, 0.0, 0.0]
    recording = load(record)
    assert recording.summary["reason"] == "terminated"
    haptic_x = recording.ticks["haptic_x_N"]
    ramp = haptic_x[-RAMP_TICKS:]
    assert abs(haptic_x[-RAMP_TICKS - 1]) > 0.3  # pressing when the signal came
    assert all(abs(a) > abs(b) for a, b in itertools.pairwise(ramp))
    assert ramp[-1] == 0.0
