"""The composite rig adapter ``rig``: which adapter serves which role (a chain ``A+B`` or
rig.yaml's ``hardware:`` section), how the parts are assembled (clock, dead-man, one fault
latch), and runs on stand-ins of the vendor libraries ending in each documented safe state:
the dead-man's pause, a stage's error, a DAQ read timing out (docs/hardware.md)."""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from dualtip.plugins.composite.assemble import assemble, plan
from dualtip.plugins.composite.clock import PacedClock
from dualtip.plugins.composite.console import DeadmanConsole, TerminalConsole
from dualtip.plugins.omega.handle import OmegaHandle
from dualtip.supervisor.inputs.protocol import Scene, SphereSpec
from dualtip.supervisor.registry import PluginError, SetupRequest, build_registry
from dualtip.supervisor.run import RunOptions, adapter_name, prepare, summarise
from fakes import FakeClock
from hardware_fakes import (
    DIODE_CHANNELS,
    NANOSTAGE_PI,
    TUBE_CHANNELS,
    FakeOmega,
    FakePIController,
    daq_modules,
    free_tips_daq,
    install,
    omega_modules,
    pi_modules,
    with_hardware,
)

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"
HARDWARE = {"pi": {"nanostage": NANOSTAGE_PI},
            "daq": {"photodiodes": DIODE_CHANNELS, "piezotube": TUBE_CHANNELS}}
SCENE = Scene(spheres=[SphereSpec(id="s1", position=(0.0, 0.0), radius=2.5e-6)])


@pytest.fixture
def devices(monkeypatch):
    """Every vendor library stood in for: an engaged Omega, a nanostage controller, a DAQ
    with both tips free."""
    omega, controller, daq = FakeOmega(), FakePIController(), free_tips_daq()
    install(monkeypatch, omega_modules(omega))
    install(monkeypatch, pi_modules({NANOSTAGE_PI["connection"]["host"]: controller}))
    install(monkeypatch, daq_modules(daq))
    return omega, controller, daq


def request(argument: str | None = None, **options) -> SetupRequest:
    return SetupRequest(sim_path=ROOT / "config" / "sim.yaml", scene=SCENE, seed=1,
                        argument=argument,
                        options={"tasks": (), "registry": build_registry(),
                                 "wall_clock": FakeClock(realtime=True), **options})


def hardware_rig(rig_config, roles=None):
    return with_hardware(rig_config, roles=roles or {"haptic": "omega"}, **HARDWARE)


def test_a_chain_name_is_the_composite_adapter_with_the_chain_as_argument():
    assert adapter_name("omega+sim") == ("rig", "omega+sim")
    assert adapter_name("rig:omega+replay:run.h5") == ("rig", "omega+replay:run.h5")
    assert adapter_name("replay:run.h5") == ("replay", "run.h5")


def test_each_role_goes_to_the_first_adapter_of_the_chain_serving_it(rig_config):
    roles, members = plan(hardware_rig(rig_config), request("omega+pi+daq+null"))
    assert roles == {"haptic": "omega", "nanostage": "pi", "photodiodes": "daq",
                     "piezotube": "daq", "motorized": "null", "console": "null",
                     "clock": "null"}
    assert list(members) == ["omega", "pi", "daq", "null"]


MOTORIZED_PI = {"connection": {"kind": "usb", "serial": "42"}, "unit": "1 mm"}


def devices_only_rig(rig_config):
    """Every role a device's: the PI adapter drives the motorized stage too."""
    hardware = {**HARDWARE, "pi": {"nanostage": NANOSTAGE_PI, "motorized": MOTORIZED_PI}}
    return with_hardware(rig_config, roles={"haptic": "omega"}, **hardware)


def test_without_an_adapter_for_the_console_the_terminal_serves_it(rig_config):
    roles, _ = plan(devices_only_rig(rig_config), request("omega+pi+daq"))
    assert roles["console"] == "terminal" and "clock" not in roles


@pytest.mark.parametrize(("chain", "message"), [
    ("omeg+sim", "unknown rig adapter 'omeg'; available: "),
    ("sim+omega", "rig chain 'sim+omega': 'omega' serves no role left by the adapters "
                  "before it"),
    ("omega+pi", "no adapter serves the photodiodes, motorized, piezotube roles"),
    ("omega++sim", "has an empty member"),
    ("rig+sim", "the rig adapter cannot be one of its own members"),
], ids=["unknown", "nothing-left", "roles-missing", "empty", "itself"])
def test_a_chain_that_cannot_serve_every_role_is_refused(rig_config, chain, message):
    with pytest.raises(PluginError, match=re.escape(message)):
        plan(hardware_rig(rig_config), request(chain))


def test_rig_yaml_names_each_roles_adapter(rig_config):
    rig = hardware_rig(rig_config, roles={"haptic": "omega", "nanostage": "pi",
                                          "photodiodes": "daq", "piezotube": "daq",
                                          "motorized": "sim", "console": "sim",
                                          "clock": "sim"})
    roles, members = plan(rig, request())
    assert roles["motorized"] == "sim" and set(members) == {"omega", "pi", "daq", "sim"}


def test_a_role_given_to_an_adapter_that_does_not_serve_it_is_refused(rig_config):
    rig = hardware_rig(rig_config, roles={"haptic": "pi"})
    with pytest.raises(PluginError, match=re.escape("hardware.roles.haptic: 'pi' does not "
                                                    "serve the haptic role")):
        plan(rig, request())


def test_without_a_chain_or_a_hardware_section_the_composite_says_what_it_needs(rig_config):
    with pytest.raises(PluginError, match=re.escape("needs rig.yaml's hardware: section")):
        plan(rig_config, request())


def test_a_device_adapter_alone_says_what_to_combine_it_with(rig_config):
    from dualtip.plugins.omega.adapter import OmegaAdapter

    with pytest.raises(PluginError, match=r"'omega' serves haptic only: .* --rig omega\+sim"):
        OmegaAdapter()(rig_config, request())


def test_the_real_handle_on_the_simulated_rig(devices, rig_config):
    setup, evaluator = assemble(rig_config, request("omega+sim"))
    try:
        assert isinstance(setup.haptic, OmegaHandle)
        assert isinstance(setup.console, DeadmanConsole)
        assert isinstance(setup.clock, PacedClock) and setup.clock.realtime
        assert evaluator is not None and not hasattr(setup, "truth")
        first = setup.rig.read()
        assert first.fault is None and math.isfinite(first.amplitude_I)
    finally:
        setup.close()
    assert devices[0].closed


def test_a_chain_of_devices_alone_keeps_wall_clock_time_and_asks_the_terminal(devices,
                                                                           rig_config,
                                                                           monkeypatch):
    install(monkeypatch, pi_modules({"192.168.0.10": devices[1],
                                     "usb:42": FakePIController(low=-12.5, high=12.5,
                                                                velocity=25.0)}))
    monkeypatch.setattr("sys.stdin", iter(()))
    wall = FakeClock(realtime=True)
    setup = assemble(devices_only_rig(rig_config), request("omega+pi+daq", wall_clock=wall))
    try:
        assert setup.clock is wall
        assert isinstance(setup.console._console, TerminalConsole)
    finally:
        setup.close()


def test_a_device_that_fails_to_open_closes_those_opened_before(monkeypatch, rig_config):
    omega = FakeOmega()
    install(monkeypatch, omega_modules(omega))
    install(monkeypatch, pi_modules({}))
    with pytest.raises(PluginError, match="cannot connect to the nanostage's PI controller"):
        assemble(hardware_rig(rig_config), request("omega+pi+sim"))
    assert omega.opened and omega.closed


def test_samples_of_several_sources_are_one_reading_and_share_the_fault(devices, rig_config):
    controller = devices[1]
    setup = assemble(hardware_rig(rig_config), request("omega+pi+daq+null"))
    try:
        controller.position["1"] = 51.0
        reading = setup.rig.read()
        assert reading.nanostage == pytest.approx([1e-6, 0.0, 0.0])
        assert reading.amplitude_I == pytest.approx(0.4)
        assert reading.motorized == [0.0, 0.0, 0.0]
        assert setup.rig.readbacks == {"nanostage"}
        devices[0].refuse = "getPosition"
        setup.haptic.position()
        assert setup.rig.read().fault.startswith("haptic device omega.3: reading the handle")
    finally:
        setup.close()


def test_the_composite_validates_every_member_without_opening_anything(rig_config):
    from dualtip.plugins.composite.adapters import composite

    with pytest.raises(PluginError, match=re.escape("add hardware.daq to rig.yaml")):
        composite.validate(rig_config, request("omega+daq+sim"))
    composite.validate(hardware_rig(rig_config), request("omega+pi+daq+sim"))


# -- runs ending in each documented safe state -------------------------------------------------


def run_on(chain: str, *, max_time: float, config: Path | None = None):
    """A pick-and-place prepared on ``chain`` whose wall clock is virtual."""
    return prepare(RunOptions(protocol=PROTOCOL, config=config, rig=chain, max_time=max_time,
                              extra={"wall_clock": FakeClock(realtime=True)}))


@pytest.fixture
def hardware_yaml(tmp_path) -> Path:
    """config/rig.yaml with the fakes' hardware section."""
    import yaml

    data = yaml.safe_load((ROOT / "config" / "rig.yaml").read_text())
    data["hardware"] = {"roles": {"haptic": "omega"}, **HARDWARE}
    data["hardware"]["pi"]["nanostage"] = {**NANOSTAGE_PI, "error_poll": "1 ms"}
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_releasing_the_button_pauses_the_run_and_pressing_it_resumes(monkeypatch):
    def hand(device, step):
        device.button = not 300 <= step < 600

    omega = FakeOmega(script=hand)
    install(monkeypatch, omega_modules(omega))
    run = run_on("omega+sim", max_time=0.9)
    forces, setpoints = [], []

    def observe(reading, sig, handle, cmd) -> None:
        forces.append(tuple(omega.force))
        setpoints.append((*run.supervisor.run.setpoints["motorized"], run.supervisor.state))

    run.loop.observers.append(observe)
    try:
        run.loop.run()
    finally:
        run.setup.close()
    events = [(round(t, 3), event, dest) for t, event, _, dest in run.events]
    paused = [e for e in events if e[1] == "pause"]
    resumed = [e for e in events if e[1] == "resume"]
    assert paused and paused[0][0] == pytest.approx(0.3, abs=2e-3)
    assert paused[0][2] == "paused"
    assert resumed and resumed[0][0] == pytest.approx(0.6, abs=2e-3)
    assert resumed[0][2].startswith("task1.")
    assert all(f == (0.0, 0.0, 0.0) for f in forces[301:599])
    held = {s[:3] for s in setpoints[302:599]}
    assert len(held) == 1 and all(s[3] == "paused" for s in setpoints[302:599])
    assert omega.closed


def test_a_stage_reporting_an_error_faults_the_run_and_holds(devices, hardware_yaml):
    omega, controller, daq = devices
    controller.fail_at_read = 100
    run = run_on("omega+pi+daq+sim", max_time=2.0, config=hardware_yaml)
    writes = []
    run.loop.observers.append(lambda *tick: writes.append(
        (len(daq.outputs["Dev1/ao0"]), run.supervisor.state)))
    try:
        run.loop.run()
    finally:
        run.setup.close()
    summary = summarise(run)
    assert summary["final_state"] == "fault" and not summary["ok"]
    assert summary["fault"].startswith("nanostage (PI (c)2024 Physik Instrumente (PI) GmbH & "
                                       "Co. KG, E-727, 0123456789, 01.22): ERR?: Motion error")
    assert summary["last_force_N"] == [0.0, 0.0, 0.0]
    assert controller.halts >= 1 and controller.closed and omega.closed
    assert all(task.closed for task in daq.tasks)
    faulted = [count for count, state in writes if state == "fault"]
    assert faulted and len(set(faulted)) == 1


def test_a_daq_read_timing_out_faults_the_run(devices, hardware_yaml):
    _, _, daq = devices
    daq.timeout_at = 400
    run = run_on("omega+pi+daq+sim", max_time=2.0, config=hardware_yaml)
    try:
        run.loop.run()
    finally:
        run.setup.close()
    summary = summarise(run)
    assert summary["final_state"] == "fault"
    assert summary["fault"] == ("NI-DAQmx: reading the photodiodes: Some or all of the "
                                "samples requested have not yet been acquired.")
    assert summary["faults"][0]["t_s"] == pytest.approx(0.2, abs=2e-3)


def test_a_paced_clock_keeps_virtual_time_in_step_with_a_wall_started_earlier():
    inner, wall = FakeClock(), FakeClock(realtime=True)
    wall.t = 5.0
    paced = PacedClock(inner, wall)
    assert paced.now() == 0.0 and paced.realtime
    paced.wait_until(0.001)
    assert (inner.t, wall.t) == (0.001, pytest.approx(5.001))
    wall.t += 0.003
    assert paced.now() == pytest.approx(0.004)


def test_the_guard_closes_newest_first_once_and_turns_sigterm_into_an_exit():
    from dualtip.plugins.composite.guard import Guard

    previous, closed = signal.getsignal(signal.SIGTERM), []
    guard = Guard()
    guard.add(lambda: closed.append("omega"))
    guard.add(lambda: 1 / 0)
    guard.add(lambda: closed.append("pi"))
    with pytest.raises(SystemExit) as caught:
        signal.getsignal(signal.SIGTERM)(signal.SIGTERM, None)
    assert caught.value.code == 128 + signal.SIGTERM
    guard.close()
    guard.close()
    assert closed == ["pi", "omega"] and signal.getsignal(signal.SIGTERM) is previous


@pytest.mark.parametrize(("signum", "status"), [("SIGTERM", 128 + 15), ("SIGINT", 1)],
                         ids=["sigterm", "ctrl-c"])
def test_a_run_stopped_by_a_signal_leaves_the_device_at_zero_force_and_closed(tmp_path, signum,
                                                                             status):
    """A run on the real handle (its stand-in; the wall clock virtual, so the machine's load
    cannot make it late), stopped by a signal after 200 ticks: the loop's hold runs, then the
    device is closed."""
    marker = tmp_path / "device.json"
    code = f"""
import atexit, json, os, signal, sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
import dualtip.supervisor.tick.loop
from fakes import FakeClock
from hardware_fakes import FakeOmega, omega_modules

dualtip.supervisor.tick.loop.WallClock = lambda: FakeClock(realtime=True)

def hand(device, step):
    if step == 200:
        os.kill(os.getpid(), signal.{signum})

device = FakeOmega(script=hand)
sys.modules.update(omega_modules(device))
atexit.register(lambda: open({str(marker)!r}, "w").write(json.dumps(
    {{"closed": device.closed, "braked": device.braked, "force": device.force,
      "steps": device.steps}})))
from dualtip.supervisor.cli.main import main
sys.exit(main(["run", {str(PROTOCOL)!r}, "--rig", "omega+sim", "--json"]))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == status, done.stderr
    state = json.loads(marker.read_text())
    assert state["closed"] and state["braked"] == 1 and state["force"] == [0.0, 0.0, 0.0]
    assert 200 <= state["steps"] <= 202
