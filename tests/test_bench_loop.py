"""``dualtip bench loop`` and the ``null`` rig: the figures are produced, the rig holds still."""

import json

import pytest
from dualtip.supervisor.bench.loop import NULL_PHASES, NULL_TICKS, PacedClock
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.registry import SetupRequest, build_registry
from dualtip.supervisor.rig import Clock, Console, Haptic, Rig
from fakes import FakeClock

FIELDS = {"rig", "rate_hz", "seconds", "ticks", "tick_p50_us", "tick_p99_us", "tick_max_us",
          "period_p99_us", "overruns", "max_rate_hz", "phases", "wall_ticks", "tick_cpu_p50_us",
          "tick_cpu_p99_us"}


@pytest.fixture(scope="module")
def null_bench():
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(["bench", "loop", "--rig", "null", "--seconds", "0.2", "--json"])
    return status, json.loads(out.getvalue().strip().splitlines()[-1])


def test_bench_loop_null_json_has_every_figure(null_bench):
    status, result = null_bench
    assert status == 0
    assert set(result) >= FIELDS
    assert (result["rig"], result["rate_hz"], result["seconds"]) == ("null", 1000.0, 0.2)
    assert 0 < result["tick_p50_us"] <= result["tick_p99_us"] <= result["tick_max_us"]
    assert 0 < result["tick_cpu_p50_us"] <= result["tick_cpu_p99_us"]
    assert result["compute_gc_collections"] == 0, "no collection inside a timed tick"
    assert result["max_rate_hz"] == int(1e6 / (2 * result["tick_p99_us"]))
    assert result["wall_ticks"] == 200, "0.2 s at 1 kHz, whatever the machine's load"
    assert 0.0 <= result["period_p50_us"] <= result["period_p99_us"] <= result["period_max_us"]
    assert 0 <= result["overruns"] <= 200


def test_bench_loop_null_holds_each_phase_for_its_ticks(null_bench):
    _, result = null_bench
    assert list(result["phases"]) == list(NULL_PHASES)
    assert all(row["ticks"] == NULL_TICKS for row in result["phases"].values())
    assert result["ticks"] == NULL_TICKS * len(NULL_PHASES)
    assert result["compute_final_state"] == NULL_PHASES[-1]
    assert result["wall_final_state"] == NULL_PHASES[0]


def test_paced_clock_steps_the_virtual_clock_and_counts_lateness_from_the_first_wait():
    inner = FakeClock()
    clock = PacedClock(inner, capacity=2)
    inner.t = 5.0
    assert clock.now() == 5.0, "before the first tick: the virtual clock's time"
    for t in (5.001, 5.002, 5.003):
        clock.wait_until(t)
        assert clock.now() >= t, "never early"
    assert inner.waits == [5.001, 5.002, 5.003]
    assert clock.count == 2 and all(clock.late >= 0.0), "one lateness per wait, up to capacity"


@pytest.mark.parametrize("argv", [["--rate", "0"], ["--seconds", "-1"]], ids=["rate", "seconds"])
def test_bench_loop_refuses_bad_options(capsys, argv):
    assert main(["bench", "loop", "--rig", "null", *argv]) == 2
    assert argv[0] in capsys.readouterr().err


def test_null_rig_satisfies_the_capability_protocols(rig_config):
    factory = build_registry().get("rig_adapters", "null")
    setup = factory(rig_config, SetupRequest(sim_path=None, scene=None, seed=0))
    for part, protocol in (("rig", Rig), ("haptic", Haptic), ("console", Console),
                           ("clock", Clock)):
        assert isinstance(getattr(setup, part), protocol), part


def test_null_rig_reads_free_tips_and_fresh_samples(rig_config):
    factory = build_registry().get("rig_adapters", "null")
    setup = factory(rig_config, SetupRequest(sim_path=None, scene=None, seed=0))
    first = setup.rig.read().t
    setup.clock.wait_until(0.5)
    reading = setup.rig.read()
    assert reading.t == 0.5 > first
    assert reading.amplitude_I * rig_config.cantilevers.I.beta == pytest.approx(0.4e-6)
    assert (reading.deflection_I, reading.deflection_II) == (0.0, 0.0)
    x, y, z = setup.haptic.position()
    assert 0.0 < x <= 0.1e-3 and 0.0 < y <= 0.2e-3 and z == 0.0
    assert setup.console.poll() is None


def test_bench_loop_record_records_every_wall_clock_tick(tmp_path):
    from dualtip.supervisor.bench.loop import _protocol, wall_clock
    from dualtip.supervisor.records.hdf5 import load

    path = tmp_path / "loop.h5"
    result = wall_clock(_protocol(tmp_path, 1000.0), "null", 1000.0, 0.2, record=path)
    assert result["wall_ticks"] == 200
    # the writer's ring holds ten seconds at 1 kHz: 0.2 s never fills it
    assert (result["recorded_ticks"], result["recorder_waits"]) == (200, 0)
    assert result["recording_failure"] is None
    ticks = load(path).ticks
    assert len(ticks["t_s"]) == 200 and set(ticks["state"]) == {NULL_PHASES[0]}


def test_bench_loop_record_closes_the_recording_when_the_run_raises(tmp_path, monkeypatch):
    from dualtip.supervisor.bench.loop import _protocol, wall_clock
    from dualtip.supervisor.records.hdf5 import load
    from dualtip.supervisor.tick.loop import Loop

    def broken(loop):
        raise RuntimeError("the loop broke")

    monkeypatch.setattr(Loop, "run", broken)
    path = tmp_path / "loop.h5"
    with pytest.raises(RuntimeError, match="the loop broke"):
        wall_clock(_protocol(tmp_path, 1000.0), "null", 1000.0, 0.2, record=path)
    assert load(path).summary == {"bench": "loop"}  # closed: the writer process wrote it


def test_paced_clock_blames_each_overrun_and_late_tick_on_its_cause():
    """Five 1 ms periods: a collection makes tick 1 overrun, the writer's write makes tick
    3 start late (tick 4 then catches up), a phase entry makes tick 4 overrun."""
    clock = PacedClock(FakeClock(), capacity=5)
    ms = 1e-3
    clock.count = 5
    clock.busy[:] = clock.busy_cpu[:] = [0.1 * ms, 1.2 * ms, 0.1 * ms, 0.1 * ms, 0.9 * ms]
    clock.step[:] = 0.05 * ms
    clock.late[:] = [0.0, 0.0, 0.1 * ms, 0.2 * ms, 0.0]
    clock.ended[:] = [1 * ms, 2 * ms, 3 * ms, 4 * ms, 5 * ms]
    clock.collected[1] = True
    clock.entered[4] = True
    clock.writes.append((1.5 * ms, 2.5 * ms))
    clock.phases = ["a", "b", "b", "c", "d"]
    blamed = clock.attribute(period=1 * ms)
    assert blamed["overrun_causes"] == {"collection": {"count": 1, "phases": {"b": 1}},
                                        "phase_entry": {"count": 1, "phases": {"d": 1}}}
    assert blamed["late_causes"] == {"recorder": {"count": 1, "phases": {"b": 1}},
                                     "behind": {"count": 1, "phases": {"c": 1}}}
