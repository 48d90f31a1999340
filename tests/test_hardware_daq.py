"""The ``daq`` adapter on a stand-in of ``nidaqmx``: the channels and their scaling into
Eq. 1 and Eq. 2, the piezotube's drive, and the safe state of a read that times out, a
laser off its photodiode, a missing driver (docs/hardware.md)."""

from __future__ import annotations

import math

import pytest
from dualtip.plugins.daq.adapter import DAQAdapter
from dualtip.supervisor.devices import DeviceFaults, VendorMissing
from dualtip.supervisor.registry import PluginError, SetupRequest
from dualtip.supervisor.tick.signals import Sensing, Signals
from hardware_fakes import (
    DIODE_CHANNELS,
    TUBE_CHANNELS,
    FakeDAQ,
    absent_modules,
    daq_modules,
    free_tips_daq,
    install,
    with_hardware,
)


@pytest.fixture
def daq(monkeypatch) -> FakeDAQ:
    daq = free_tips_daq()
    install(monkeypatch, daq_modules(daq))
    return daq


def open_daq(rig_config, faults=None, *, photodiodes=DIODE_CHANNELS, piezotube=TUBE_CHANNELS,
             **settings):
    section = {"photodiodes": photodiodes, "piezotube": piezotube, **settings}
    rig = with_hardware(rig_config, roles={"photodiodes": "daq"},
                        daq={k: v for k, v in section.items() if v is not None})
    options = {} if faults is None else {"faults": faults}
    return DAQAdapter().parts(rig, SetupRequest(None, None, 0, options=options))


def sensed(rig_config, reading) -> Signals:
    signals = Signals()
    Sensing(rig_config.cantilevers).update(reading, signals)
    return signals


def test_bring_up_creates_the_channels_zeroes_the_free_tips_and_centres_the_tube(daq,
                                                                               rig_config):
    parts = open_daq(rig_config)
    inputs = daq.tasks[0]
    assert inputs.channels == ["Dev1/ai0", "Dev1/ai1", "Dev1/ai3", "Dev1/ai2",
                               "Dev1/ai4", "Dev1/ai5", "Dev1/ai7", "Dev1/ai6"]
    assert inputs.started and daq.channel_settings["Dev1/ai1"]["terminal"].name == "DIFF"
    assert daq.channel_settings["Dev1/ao0"]["range"] == (-10.0, 10.0)
    assert daq.reads == 200 and parts.rig.offsets == pytest.approx({"I": 0.1, "II": 0.1})
    assert [daq.outputs[c] for c in TUBE_CHANNELS["channels"]] == [[0.0]] * 3
    assert parts.roles == {"photodiodes", "piezotube"} and parts.rig.readbacks == frozenset()


def test_volts_are_scaled_so_that_eq1_and_eq2_give_metres_and_newtons(daq, rig_config):
    rig = open_daq(rig_config).rig
    daq.inputs["Dev1/ai1"] = 0.1 + 0.5
    signals = sensed(rig_config, rig.read())
    c = rig_config.cantilevers
    assert signals.amplitude_I == pytest.approx(c.I.beta * 0.2 * 2.0)
    assert signals.amplitude_II == pytest.approx(0.4e-6)
    assert signals.force_I == pytest.approx(c.I.k_n * c.I.S_n * 0.5)
    assert signals.force_II == pytest.approx(0.0, abs=1e-15)
    assert rig.lateral == {"I": 0.0, "II": 0.0}


def test_a_configured_vertical_offset_is_used_as_given(daq, rig_config):
    diodes = {tip: {**wiring, "vertical_offset": "0.3 V"} for tip, wiring in
              DIODE_CHANNELS.items()}
    rig = open_daq(rig_config, photodiodes=diodes).rig
    assert daq.reads == 0
    assert rig.read().deflection_I == pytest.approx(0.1 - 0.3)


def test_piezotube_set_points_become_volts_within_the_output_range(daq, rig_config):
    tube = {**TUBE_CHANNELS, "directions": [1, -1, 1], "offset": [0.0, 0.0, "1 V"],
            "gain": ["1 um/V", "2 um/V", "1 um/V"]}
    rig = open_daq(rig_config, piezotube=tube).rig
    rig.move("piezotube", 1e-6, 2e-6, 0.5e-6)
    assert [daq.outputs[c][-1] for c in tube["channels"]] == pytest.approx([1.0, -1.0, 1.5])
    rig.move("piezotube", 20e-6, 0.0, 0.0)
    assert daq.outputs["Dev1/ao0"][-1] == 10.0 and rig.clamped == 1


def test_a_read_that_times_out_faults_and_the_tube_keeps_its_voltage(daq, rig_config):
    faults = DeviceFaults()
    rig = open_daq(rig_config, faults).rig
    rig.move("piezotube", 1e-6, 0.0, 0.0)
    daq.timeout_at = daq.reads + 2
    assert math.isfinite(rig.read().amplitude_I) and math.isfinite(rig.read().amplitude_I)
    reading = rig.read()
    assert all(math.isnan(v) for v in (reading.amplitude_I, reading.amplitude_II,
                                       reading.deflection_I, reading.deflection_II))
    assert reading.fault == ("NI-DAQmx: reading the photodiodes: Some or all of the samples "
                             "requested have not yet been acquired.")
    written = len(daq.outputs["Dev1/ao0"])
    rig.move("piezotube", 2e-6, 0.0, 0.0)
    assert len(daq.outputs["Dev1/ao0"]) == written and daq.outputs["Dev1/ao0"][-1] == 1.0


def test_a_laser_off_its_photodiode_is_a_fault(daq, rig_config):
    faults = DeviceFaults()
    rig = open_daq(rig_config, faults).rig
    daq.inputs["Dev1/ai4"] = 0.1
    assert math.isnan(rig.read().amplitude_II)
    assert faults.reason == ("NI-DAQmx: photodiode II: sum 0.1 V below 0.5 V: the laser is off "
                             "the photodiode")


def test_without_the_driver_the_adapter_says_what_to_install(monkeypatch, rig_config):
    install(monkeypatch, daq_modules(FakeDAQ({}, driver=False)))
    with pytest.raises(VendorMissing) as caught:
        open_daq(rig_config)
    assert str(caught.value).startswith("NI-DAQmx library was not found: install NI's "
                                        "NI-DAQmx driver")


def test_without_the_package_the_adapter_says_what_to_install(monkeypatch, rig_config):
    install(monkeypatch, absent_modules("nidaqmx"))
    with pytest.raises(VendorMissing, match=r"nidaqmx is not installed \(pip install "
                                            r"'dualtip\[daq\]'\)"):
        open_daq(rig_config)


def test_an_unknown_channel_is_one_line_and_the_tasks_are_closed(monkeypatch, rig_config):
    daq = free_tips_daq()
    del daq.inputs["Dev1/ai7"]
    install(monkeypatch, daq_modules(daq))
    with pytest.raises(PluginError) as caught:
        open_daq(rig_config)
    assert str(caught.value) == ("NI-DAQmx: Physical channel specified does not exist: "
                                 "Dev1/ai7")
    assert all(task.closed for task in daq.tasks)


def test_close_stops_and_releases_the_tasks_once(daq, rig_config):
    parts = open_daq(rig_config)
    parts.close()
    parts.close()
    assert all(task.closed and not task.started for task in daq.tasks)


def test_photodiodes_alone_serve_one_role(daq, rig_config):
    parts = open_daq(rig_config, piezotube=None)
    assert parts.roles == {"photodiodes"} and len(daq.tasks) == 1
    with pytest.raises(ValueError, match="does not drive the piezotube"):
        parts.rig.move("piezotube", 0.0, 0.0, 0.0)
