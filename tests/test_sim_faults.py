"""Injected faults of the simulated rig end in their documented states (docs/faults.md)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from dualtip.plugins.sim.faults import FAULTS, inject
from dualtip.plugins.sim.rig import SimRig
from dualtip.supervisor.run import RunOptions, prepare, summarise

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"


def run_with(*faults, max_time=60.0):
    run = prepare(RunOptions(protocol=PROTOCOL, max_time=max_time,
                             extra={"sim_faults": faults}))
    run.loop.run()
    return run, summarise(run)


END_STATES = {
    "photodiode_dropout": (("photodiode_dropout", 1.5), "photodiode I amplitude not finite",
                           (1.5, 1.5)),
    "frozen_piezotube": (("frozen_piezotube", 1.0), "piezotube set-point reached its travel",
                         (3.0, 6.0)),
    "amplitude_drift": (("amplitude_drift", 1.5), "(amplitude drift)", (1.5, 3.0)),
    "force_spike": (("force_spike", 1.5), "force on Tip I", (1.5, 1.5)),
}


@pytest.mark.parametrize(("fault", "cause", "when"), END_STATES.values(), ids=END_STATES.keys())
def test_injected_fault_ends_in_fault_with_zero_force(fault, cause, when):
    run, summary = run_with(fault)
    assert summary["ok"] is False
    assert summary["final_state"] == "fault"
    assert cause in summary["fault"]
    t, _ = run.supervisor.faults[0]
    assert when[0] - 1e-9 <= t <= when[1] + 1e-9
    assert summary["last_force_N"] == [0.0, 0.0, 0.0]
    assert run.setup.haptic.force == [0.0, 0.0, 0.0]


def test_frozen_piezotube_after_the_detection_goes_unnoticed():
    """Open loop, no readback: a freeze once Tip II is set is not something it can see;
    Tip II's alignment never meets the sphere and the run ends at its time limit."""
    _, summary = run_with(("frozen_piezotube", 4.3), max_time=40.0)
    assert summary["ok"] is False and "fault" not in summary
    assert summary["final_state"].startswith("task1.alignII.")


def test_sphere_slip_with_nothing_held_changes_nothing():
    _, plain = run_with()
    _, slipped = run_with(("sphere_slip", 1.0))
    assert slipped["final_state"] == plain["final_state"] == "done"
    assert slipped["tasks"][0]["final_m"] == plain["tasks"][0]["final_m"]


def test_sphere_slip_in_transport_is_detected_as_lost():
    """The held sphere slips out while transported (state D): `lost` within 20 ms."""
    run = prepare(RunOptions(protocol=PROTOCOL))
    loop, sup, clock = run.loop, run.supervisor, run.setup.clock
    loop.start()
    deadline = 0.0
    while sup.state != "task1.pickplace.D" and deadline < 60.0:
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
    slip_at = clock.now() + 0.1
    inject(run.setup.rig, "sphere_slip", slip_at)
    while sup.state.startswith("task1.pickplace.") and sup.state != "task1.pickplace.lost":
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
    lost = [t for t, event, _, _ in run.events if event == "lost"]
    assert lost and slip_at <= lost[0] <= slip_at + 0.02
    assert run.evaluator.world.spheres[0].lost


def test_faults_are_armed_only_from_their_time():
    faults = (("frozen_piezotube", 0.01),)
    run = prepare(RunOptions(protocol=PROTOCOL, extra={"sim_faults": faults}))
    world = run.evaluator.world
    world.step(5e-3)
    assert not world.piezotube.frozen
    world.step(5e-3)
    assert world.piezotube.frozen
    assert isinstance(run.setup.rig.adapter, SimRig)  # behind the piezotube compensation


def test_every_kind_is_documented():
    text = (ROOT / "docs" / "faults.md").read_text(encoding="utf-8")
    assert all(f"`{kind}`" in text for kind in FAULTS)


def dualtip(*args):
    return subprocess.run([sys.executable, "-m", "dualtip.supervisor.cli.main", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=False)


def test_must_show_photodiode_dropout_through_the_cli():
    done = dualtip("run", "protocols/pick_place.yaml", "--sim-fault", "photodiode_dropout@1.5s",
                   "--json")
    assert done.returncode == 1, done.stderr
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["ok"] is False
    assert summary["final_state"] == "fault"
    assert "photodiode" in summary["fault"] and "dropout" in summary["fault"]
    assert summary["last_force_N"] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(("value", "message"), [
    ("photodiode_dropot@1s", "--sim-fault: photodiode_dropot: unknown fault kind"),
    ("photodiode_dropout@soon", "argument --sim-fault"),
    ("photodiode_dropout@3 m", "argument --sim-fault"),
    ("photodiode_dropout@-1s", "argument --sim-fault"),
    ("photodiode_dropout", "argument --sim-fault: expected KIND@TIME"),
], ids=["kind", "time_text", "time_unit", "time_negative", "no_time"])
def test_bad_sim_fault_exits_2_naming_the_option(value, message):
    done = dualtip("run", "protocols/pick_place.yaml", "--sim-fault", value)
    assert done.returncode == 2
    assert message in done.stderr
    assert "Traceback" not in done.stderr
