"""``--realtime``: the loop pinned to a core, SCHED_FIFO asked for; a refusal is a clear
warning and the run goes on; policy and affinity restored afterwards. The operating system
is faked: a test must not make the test process a real-time one."""

from __future__ import annotations

import os

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.tick.realtime import PRIORITY, Realtime
from fakes import PROTOCOL


class FakeOs:
    """``os``'s scheduling calls on a process allowed cores 0–3, SCHED_OTHER."""

    def __init__(self, monkeypatch, fifo_permitted: bool):
        self.affinity, self.policy, self.priority = {0, 1, 2, 3}, os.SCHED_OTHER, 0
        self.permitted = fifo_permitted
        self.reset_on_fork = False
        for name in ("sched_getaffinity", "sched_setaffinity", "sched_getscheduler",
                     "sched_getparam", "sched_setscheduler"):
            monkeypatch.setattr(os, name, getattr(self, name))

    def sched_getaffinity(self, pid):
        return set(self.affinity)

    def sched_setaffinity(self, pid, cores):
        self.affinity = set(cores)

    def sched_getscheduler(self, pid):
        return self.policy

    def sched_getparam(self, pid):
        return os.sched_param(self.priority)

    def sched_setscheduler(self, pid, policy, param):
        self.reset_on_fork = bool(policy & os.SCHED_RESET_ON_FORK)
        policy &= ~os.SCHED_RESET_ON_FORK
        if policy == os.SCHED_FIFO and not self.permitted:
            raise PermissionError(1, "Operation not permitted")
        self.policy, self.priority = policy, param.sched_priority


def test_where_permitted_the_loop_is_pinned_and_fifo_and_both_are_restored(monkeypatch):
    fake = FakeOs(monkeypatch, fifo_permitted=True)
    with Realtime() as grant:
        assert fake.affinity == {3} and (fake.policy, fake.priority) == (os.SCHED_FIFO,
                                                                          PRIORITY)
        assert fake.reset_on_fork, "the processes the run starts do not inherit SCHED_FIFO"
    assert (grant.core, grant.policy, grant.priority, grant.warnings) == (
        3, "SCHED_FIFO", PRIORITY, [])
    assert grant.describe() == f"realtime: pinned to core 3, SCHED_FIFO priority {PRIORITY}"
    assert fake.affinity == {0, 1, 2, 3} and (fake.policy, fake.priority) == (os.SCHED_OTHER,
                                                                              0)


def test_where_fifo_is_refused_it_says_so_and_the_run_goes_on_pinned(monkeypatch, capsys):
    fake = FakeOs(monkeypatch, fifo_permitted=False)
    status = main(["run", str(PROTOCOL), "--rig", "null", "--max-time", "0.05", "--realtime"])
    err = capsys.readouterr().err
    assert status == 1, "the null rig's run ends at its time limit"
    assert "dualtip: warning: SCHED_FIFO not permitted (Operation not permitted)" in err
    assert "RLIMIT_RTPRIO" in err
    assert "dualtip: realtime: pinned to core 3, SCHED_OTHER" in err
    assert fake.affinity == {0, 1, 2, 3} and fake.policy == os.SCHED_OTHER


def test_without_the_calls_it_warns_twice_and_pins_nothing(monkeypatch):
    for name in ("sched_getaffinity", "sched_getscheduler"):
        monkeypatch.delattr(os, name)
    with Realtime() as grant:
        pass
    assert grant.core is None and grant.policy == "SCHED_OTHER"
    assert [w.split(" (")[0] for w in grant.warnings] == [
        "could not pin the loop to a core", "SCHED_FIFO not permitted"]
    assert all("not available on this platform" in w for w in grant.warnings)


@pytest.mark.parametrize("permitted", [True, False], ids=["fifo", "refused"])
def test_bench_loop_reports_what_it_got(monkeypatch, capsys, permitted):
    import json

    FakeOs(monkeypatch, fifo_permitted=permitted)
    rests = []
    monkeypatch.setattr("dualtip.supervisor.bench.loop.time.sleep", rests.append)
    monkeypatch.setattr("dualtip.supervisor.bench.loop.NULL_TICKS", 50)
    monkeypatch.setattr("dualtip.supervisor.bench.loop.NULL_PHASES", ("task1.alignI.explore",))
    assert main(["bench", "loop", "--rig", "null", "--seconds", "0.01", "--json",
                 "--realtime"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["realtime"]["core"] == 3
    assert result["realtime"]["policy"] == ("SCHED_FIFO" if permitted else "SCHED_OTHER")
    assert bool(result["realtime"]["warnings"]) is not permitted
    clock = result["clock"]
    assert clock["policy"] == result["realtime"]["policy"], "paced for what was granted"
    assert clock["spin_us"] == (200.0 if permitted else 300.0)
    assert clock["waits"] == 10 and clock["sleeps_each_period"]
    assert len(rests) == (1 if permitted else 0), (
        "under FIFO the wall-clock part waits a real-time period after the flat-out part")
