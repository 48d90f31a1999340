"""The wall clock's pacing (``dualtip.supervisor.tick.pacing``) on a fake time source: how long
it sleeps and spins for a period and a scheduling policy. No real sleep, no wall clock."""

import math
import os

import pytest
from dualtip.supervisor.run import RunOptions, prepare
from dualtip.supervisor.tick.loop import Loop
from dualtip.supervisor.tick.pacing import (
    FIFO_LATE,
    FIFO_OWED,
    FIFO_REST,
    FIFO_SPIN,
    OTHER_SPIN,
    Pacing,
    WallClock,
    thread_is_fifo,
)
from fakes import PROTOCOL, FakeClock

US = 1e-6


class FakeTime:
    """A time source whose every reading costs ``read_cost`` s (so a spin advances it) and
    whose sleep returns ``overshoot`` s late; ``slept`` lists the sleeps asked for."""

    def __init__(self, read_cost: float = 0.5 * US, overshoot: float = 20 * US):
        self.t = 100.0
        self.read_cost, self.overshoot = read_cost, overshoot
        self.slept: list[float] = []

    def __call__(self) -> float:
        self.t += self.read_cost
        return self.t

    def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.t += seconds + self.overshoot


def paced(period: float, fifo: bool, tick: float, periods: int = 200,
          overshoot: float = 20 * US) -> tuple[WallClock, FakeTime, list[float]]:
    """A loop of ``periods`` ticks costing ``tick`` s each on a ``WallClock`` paced for
    ``period`` and ``fifo``; returns the clock, the time source, and how late each wait
    returned (s)."""
    source = FakeTime(overshoot=overshoot)
    clock = WallClock(time_source=source, sleep=source.sleep)
    clock.pace(period, fifo=fifo)
    late = []
    deadline = clock.now()
    for _ in range(periods):
        source.t += tick
        deadline += period
        clock.wait_until(deadline)
        late.append(clock.now() - deadline)
    return clock, source, late


@pytest.mark.parametrize("rate", [1000, 4000], ids=["1kHz", "4kHz"])
def test_under_fifo_the_clock_sleeps_to_its_margin_every_period(rate):
    period = 1.0 / rate
    clock, source, late = paced(period, fifo=True, tick=20 * US)
    assert clock.pacing.spin == pytest.approx(FIFO_SPIN)
    assert clock.sleeps == clock.waits == 200, "a sleep in every period: never spins through"
    assert source.slept[1] == pytest.approx(period - 20 * US - FIFO_SPIN, abs=2 * US)
    assert clock.spin_s / clock.waits == pytest.approx(FIFO_SPIN - 20 * US, abs=2 * US), (
        "woken 20 µs late, it spins the rest of its margin")
    assert all(0.0 <= x <= 1 * US for x in late), "on time to the spin's resolution"


@pytest.mark.parametrize(("rate", "tick"), [(4000, 60 * US), (10_000, 20 * US)],
                         ids=["4kHz-sim", "10kHz"])
def test_under_fifo_a_period_shorter_than_tick_and_margin_still_rests(rate, tick):
    """Where the margin does not fit after the tick, the clock sleeps its rest anyway: a
    FIFO loop that spun through would be throttled 50 ms a second."""
    period = 1.0 / rate
    clock, source, late = paced(period, fifo=True, tick=tick)
    assert clock.pacing.rest == pytest.approx(FIFO_REST * period)
    assert clock.pacing.spin <= period - clock.pacing.rest
    assert clock.sleeps == clock.waits == 200
    assert source.slept[1:] == pytest.approx([FIFO_REST * period] * 199, abs=2 * US)
    assert all(0.0 <= x <= 1 * US for x in late)


def test_under_fifo_a_rest_that_would_wake_too_near_the_deadline_is_owed_then_taken():
    """Ticks leaving the rest and less than ``FIFO_LATE`` beyond it: the rest is skipped (a
    late wake-up would overrun) until ``FIFO_OWED`` is owed, then taken every period."""
    period = 250 * US
    rest = FIFO_REST * period
    tick = period - rest - 0.5 * FIFO_LATE
    clock, source, _ = paced(period, fifo=True, tick=tick, periods=2000, overshoot=5 * US)
    skipped = math.ceil(FIFO_OWED / rest)
    assert len(source.slept) < clock.waits and source.slept
    assert clock.sleeps <= clock.waits - skipped, "no rest until FIFO_OWED was owed"
    assert clock.sleeps > 0.7 * (clock.waits - skipped), "then the rest most periods"
    asleep = (sum(source.slept) + source.overshoot * len(source.slept)) / (period * 2000)
    assert asleep > 0.05, "more than the kernel keeps back"
    assert clock.owed <= FIFO_OWED + rest


def test_under_fifo_the_kernel_keeps_more_than_rt_throttling_would_take():
    period = 250 * US
    clock, source, _ = paced(period, fifo=True, tick=30 * US)
    asleep = sum(source.slept) + source.overshoot * len(source.slept)
    assert asleep / (period * clock.waits) >= FIFO_REST > 0.05, (
        "asleep for more of each period than the 5 % the kernel keeps back")


def test_under_other_the_clock_sleeps_to_its_margin_at_1khz():
    clock, source, late = paced(1e-3, fifo=False, tick=20 * US, overshoot=150 * US)
    assert clock.pacing.spin == OTHER_SPIN
    assert source.slept[0] == pytest.approx(1e-3 - 20 * US - OTHER_SPIN, abs=2 * US)
    assert clock.sleeps == clock.waits
    assert all(0.0 <= x <= 1 * US for x in late), "a 150 µs overshoot lands inside the spin"


def test_under_other_above_3_3_khz_the_clock_spins_through_each_period():
    clock, source, _late = paced(250 * US, fifo=False, tick=20 * US)
    assert clock.sleeps == 0 and source.slept == []
    assert not clock.pacing.sleeps
    assert clock.pacing.describe() == (
        "SCHED_OTHER: spins through each 250 µs period (spin margin 300 µs)")
    assert clock.spin_s / clock.waits == pytest.approx(230 * US, abs=2 * US)


def test_a_tick_that_ran_past_its_deadline_is_neither_slept_nor_spun_for():
    source = FakeTime()
    clock = WallClock(time_source=source, sleep=source.sleep)
    clock.pace(250 * US, fifo=True)
    source.t += 400 * US
    clock.wait_until(250 * US)
    assert (clock.sleeps, source.slept) == (0, [])
    assert clock.spin_s <= 1 * US


def test_the_report_says_what_the_clock_does():
    clock, _, _ = paced(250 * US, fifo=True, tick=20 * US, periods=3)
    report = clock.report()
    assert report["policy"] == "SCHED_FIFO" and report["spin_us"] == pytest.approx(200.0)
    assert report["rest_us"] == pytest.approx(25.0)
    assert (report["period_us"], report["waits"], report["sleeps"]) == (250.0, 3, 3)
    assert report["describe"] == ("SCHED_FIFO: sleeps to 200 µs before each deadline, at least "
                                  "25 µs a period, then spins")


def test_pace_reads_the_calling_threads_policy(monkeypatch):
    monkeypatch.setattr(os, "sched_getscheduler", lambda pid: os.SCHED_FIFO)
    assert thread_is_fifo()
    assert WallClock().pace(1e-3) == Pacing(FIFO_SPIN, "SCHED_FIFO", 1e-3, FIFO_REST * 1e-3)
    monkeypatch.delattr(os, "sched_getscheduler")
    assert not thread_is_fifo(), "unknowable: taken for an ordinary thread"


class PacingClock(FakeClock):
    """A fake clock that records the periods it is told to pace for."""

    def __init__(self):
        super().__init__(realtime=False)
        self.paced: list[float] = []

    def pace(self, period: float) -> None:
        self.paced.append(period)


def test_the_loop_tells_its_clock_the_period_before_the_first_tick():
    run = prepare(RunOptions(protocol=PROTOCOL, rig="null", max_time=0.002))
    clock = PacingClock()
    run.setup.clock = clock
    loop = Loop(run.setup, run.supervisor, rate=4000, max_time=0.002)
    stats = loop.run()
    assert clock.paced == [pytest.approx(250 * US)]
    assert stats.ticks == 8


@pytest.mark.parametrize("realtime", [True, False], ids=["wall", "virtual"])
def test_on_the_wall_clock_the_loop_runs_with_short_switches(realtime):
    """A thread beside the loop keeps the interpreter's lock ≤ 0.1 ms once the loop asks."""
    import sys

    from dualtip.supervisor.tick.threads import SWITCH_INTERVAL

    before = sys.getswitchinterval()
    seen = []
    run = prepare(RunOptions(protocol=PROTOCOL, rig="null", max_time=0.002))
    run.setup.clock = FakeClock(realtime=realtime)
    loop = Loop(run.setup, run.supervisor, rate=1000, max_time=0.002,
                observers=(lambda *_: seen.append(sys.getswitchinterval()),))
    loop.run()
    want = SWITCH_INTERVAL if realtime else before
    assert seen and all(x == pytest.approx(want, rel=1e-6) for x in seen)
    assert sys.getswitchinterval() == before
