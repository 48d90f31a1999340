"""Device traces of a recorded run (``hardware_traces.py``, HDF5) replayed through each
hardware adapter: the adapters' scaling and frames give back the recorded SI values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.daq.adapter import DAQAdapter
from dualtip.plugins.omega.adapter import OmegaAdapter
from dualtip.plugins.pi.adapter import PIAdapter
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.registry import SetupRequest
from dualtip.supervisor.tick.signals import Sensing, Signals
from hardware_fakes import (
    FakeDAQ,
    FakeOmega,
    FakePIController,
    daq_modules,
    install,
    omega_modules,
    pi_modules,
    with_hardware,
)
from hardware_traces import read_trace, write_traces

ROOT = Path(__file__).resolve().parents[1]
REQUEST = SetupRequest(sim_path=None, scene=None, seed=0)


@pytest.fixture(scope="module")
def traces(tmp_path_factory, rig_config) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("traces")
    recording = folder / "run.h5"
    assert main(["run", str(ROOT / "protocols" / "pick_place.yaml"), "--record",
                 str(recording), "--max-time", "14"]) == 1
    return write_traces(recording, folder, rig_config)


def test_the_traces_are_small_and_hold_a_moving_run(traces):
    assert all(path.stat().st_size < 400_000 for path in traces.values())
    _, omega = read_trace(traces["omega"])
    assert np.ptp(omega["handle_m"][:, 0]) > 1e-3 and np.ptp(omega["haptic_N"][:, 0]) > 0.1


def test_the_omega_trace_gives_back_the_handle_and_its_forces_in_the_devices_frame(
        traces, rig_config, monkeypatch):
    settings, trace = read_trace(traces["omega"])
    rows = iter(trace["device_position_m"])

    def replay(device, step):
        device.position = [float(v) for v in next(rows)]

    device = FakeOmega(script=replay)
    install(monkeypatch, omega_modules(device))
    rig = with_hardware(rig_config, roles={"haptic": "omega"}, omega=settings)
    handle = OmegaAdapter().parts(rig, REQUEST).haptic
    positions, work_handle, work_device = [], [], []
    origin = np.array(settings["origin"])
    for force in trace["haptic_N"]:
        p = handle.position()
        handle.apply_force(*force)
        positions.append(p)
        work_handle.append(float(np.dot(p, force)))
        work_device.append(float(np.dot(np.array(device.position) - origin, device.force)))
    np.testing.assert_allclose(positions, trace["handle_m"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(work_device, work_handle, rtol=0, atol=1e-12)
    assert max(abs(w) for w in work_handle) > 1e-4


def test_the_pi_trace_gives_back_the_readback_and_sends_the_set_points_in_its_units(
        traces, rig_config, monkeypatch):
    settings, trace = read_trace(traces["pi"])
    controller = FakePIController(axes=settings["axes"])
    install(monkeypatch, pi_modules({settings["connection"]["host"]: controller}))
    rig = with_hardware(rig_config, roles={"nanostage": "pi"}, pi={"nanostage": settings})
    stage = PIAdapter().parts(rig, REQUEST).rig
    readback, sent = [], []
    for position, setpoint in zip(trace["controller_position"], trace["setpoint_m"],
                                  strict=True):
        stage.move("nanostage", *setpoint)
        sent.append(controller.moves[-1])
        controller.position.update(zip(settings["axes"], map(float, position), strict=True))
        readback.append(list(stage.read().nanostage))
    np.testing.assert_allclose(readback, trace["readback_m"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(sent, trace["controller_target"], rtol=0, atol=1e-9)


def test_the_daq_trace_gives_back_amplitudes_and_forces_by_eq1_and_eq2(traces, rig_config,
                                                                       monkeypatch):
    settings, trace = read_trace(traces["daq"])
    wiring = settings["photodiodes"]
    channels = [wiring[tip][kind] for tip in ("I", "II")
                for kind in ("sum", "vertical", "lateral", "amplitude")]
    volts = trace["input_V"]
    daq = FakeDAQ({name: (lambda i, c=column: volts[i, c]) for column, name in
                   enumerate(channels)}, tuple(settings["piezotube"]["channels"]))
    install(monkeypatch, daq_modules(daq))
    rig = with_hardware(rig_config, roles={"photodiodes": "daq"}, daq=settings)
    front = DAQAdapter().parts(rig, REQUEST).rig
    sensing, signals = Sensing(rig_config.cantilevers), Signals()
    amplitudes, forces = [], []
    for setpoint in trace["piezotube_set_m"]:
        sensing.update(front.read(), signals)
        amplitudes.append((signals.amplitude_I, signals.amplitude_II))
        forces.append((signals.force_I, signals.force_II))
        front.move("piezotube", *setpoint)
    np.testing.assert_allclose(amplitudes, trace["amplitude_m"], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(forces, trace["force_N"], rtol=1e-9, atol=1e-18)
    written = np.column_stack([daq.outputs[c][1:] for c in settings["piezotube"]["channels"]])
    np.testing.assert_allclose(written, trace["piezotube_out_V"], rtol=0, atol=1e-12)
