"""The ``pi`` adapter on a stand-in of PIPython's ``GCSDevice``: connection, servo and
referencing, the limits checked against rig.yaml, moves and readback in the stage's frame,
halting, closing, and a stage reporting an error (docs/hardware.md)."""

from __future__ import annotations

import math
import re

import pytest
from dualtip.plugins.pi.adapter import PIAdapter
from dualtip.supervisor.devices import DeviceFaults, VendorMissing
from dualtip.supervisor.registry import PluginError, SetupRequest
from hardware_fakes import NANOSTAGE_PI, FakePIController, install, pi_modules, with_hardware

HOST = NANOSTAGE_PI["connection"]["host"]


@pytest.fixture
def controller(monkeypatch) -> FakePIController:
    controller = FakePIController()
    install(monkeypatch, pi_modules({HOST: controller}))
    return controller


def open_pi(rig_config, faults=None, *, motorized=None, **nanostage):
    pi = {"nanostage": {**NANOSTAGE_PI, **nanostage}}
    if motorized is not None:
        pi["motorized"] = motorized
    rig = with_hardware(rig_config, roles={"nanostage": "pi"}, pi=pi)
    options = {} if faults is None else {"faults": faults}
    return PIAdapter().parts(rig, SetupRequest(None, None, 0, options=options))


def test_bring_up_identifies_servos_and_centres_the_stage_in_its_range(controller, rig_config):
    parts = open_pi(rig_config)
    assert parts.roles == {"nanostage"} and parts.realtime
    assert parts.identity["nanostage"].startswith("(c)2024 Physik Instrumente (PI)")
    assert all(controller.servo.values()) and controller.timeout_ms == 20
    assert controller.errcheck is False
    assert parts.rig.read().nanostage == pytest.approx([0.0, 0.0, 0.0])


@pytest.mark.parametrize(("connection", "address"), [
    ({"kind": "usb", "serial": "119012345"}, "usb:119012345"),
    ({"kind": "rs232", "port": "/dev/ttyUSB0"}, "rs232:/dev/ttyUSB0"),
    ({"kind": "tcpip", "host": "10.0.0.7", "via": "socket"}, "10.0.0.7"),
], ids=["usb", "rs232", "socket"])
def test_each_connection_kind_reaches_its_controller(monkeypatch, rig_config, connection,
                                                     address):
    controller = FakePIController()
    install(monkeypatch, pi_modules({address: controller}))
    open_pi(rig_config, connection=connection)
    assert controller.connected


def test_no_controller_at_the_address_is_one_clear_line(monkeypatch, rig_config):
    install(monkeypatch, pi_modules({}))
    with pytest.raises(PluginError) as caught:
        open_pi(rig_config)
    assert str(caught.value) == ("cannot connect to the nanostage's PI controller (TCP/IP "
                                 "192.168.0.10:50000): Unable to connect (-9): no controller "
                                 "at 192.168.0.10")


def test_a_missing_axis_is_refused(controller, rig_config):
    with pytest.raises(PluginError, match="has no axis Z"):
        open_pi(rig_config, axes=["1", "2", "Z"])
    assert controller.closed


def test_unreferenced_axes_are_refused_unless_referencing_is_auto(monkeypatch, rig_config):
    controller = FakePIController(referenced=False)
    install(monkeypatch, pi_modules({HOST: controller}))
    with pytest.raises(PluginError, match="axes 1, 2, 3 are not referenced; set reference: auto"):
        open_pi(rig_config)
    assert controller.closed and controller.references == 0
    open_pi(rig_config, reference="auto")
    assert controller.references == 1 and all(controller.referenced.values())


def test_a_travel_beyond_the_controllers_range_is_refused(monkeypatch, rig_config):
    install(monkeypatch, pi_modules({HOST: FakePIController(high=40.0)}))
    with pytest.raises(PluginError, match=r"rig.yaml's travel on x \(50 µm about 20 µm\) "
                                          r"exceeds the controller's range of axis 1 \(0 to 40"):
        open_pi(rig_config)


def test_a_velocity_below_what_the_supervisor_commands_is_refused(monkeypatch, rig_config):
    controller = FakePIController(velocity=10.0)
    install(monkeypatch, pi_modules({HOST: controller}))
    with pytest.raises(PluginError, match="moves at 10 µm/s, below the 50 µm/s the supervisor "
                                          "may command"):
        open_pi(rig_config)
    open_pi(rig_config, velocity="100 um/s")
    assert controller.velocity == dict.fromkeys(("1", "2", "3"), pytest.approx(100.0))


def test_moves_and_readback_follow_the_stages_frame(controller, rig_config):
    rig = open_pi(rig_config, directions=[1, -1, 1],
                  centre=["25 um", "25 um", "5 um"]).rig
    rig.move("nanostage", 1e-6, 2e-6, 0.0)
    assert controller.moves[-1] == pytest.approx([26.0, 23.0, 5.0])
    assert rig.read().nanostage == pytest.approx([1e-6, 2e-6, 0.0])
    rig.move("nanostage", 1e-6, 2e-6, 0.0)
    assert len(controller.moves) == 1


def test_a_set_point_beyond_the_travel_is_kept_at_its_edge(controller, rig_config):
    rig = open_pi(rig_config).rig
    rig.move("nanostage", 30e-6, -30e-6, 0.0)
    assert controller.moves[-1] == pytest.approx([75.0, 25.0, 50.0])


def test_a_stage_reporting_an_error_halts_and_faults(controller, rig_config):
    faults = DeviceFaults()
    rig = open_pi(rig_config, faults, error_poll="1 ms").rig
    controller.fail_at_read = 3
    for _ in range(3):
        assert math.isfinite(rig.read().nanostage[0])
    reading = rig.read()
    assert all(math.isnan(v) for v in reading.nanostage)
    assert reading.fault == faults.reason
    assert faults.reason.startswith("nanostage (PI (c)2024 Physik Instrumente (PI) GmbH & Co. "
                                    "KG, E-727, 0123456789, 01.22): ERR?: Motion error")
    assert controller.halts == 1
    rig.move("nanostage", 1e-6, 0.0, 0.0)
    assert controller.moves == []


def test_a_refused_move_is_caught_by_the_error_poll(controller, rig_config):
    faults = DeviceFaults()
    rig = open_pi(rig_config, faults, error_poll="1 ms").rig
    controller.servo["2"] = False
    rig.move("nanostage", 1e-6, 0.0, 0.0)
    rig.read()
    assert "ERR?: Unallowable move attempted on unreferenced axis, or move attempted with "\
           "servo off (5)" in faults.reason


def test_a_readback_that_raises_is_a_fault(controller, rig_config, monkeypatch):
    from hardware_fakes import FakeGCSDevice, FakeGCSError

    faults = DeviceFaults()
    rig = open_pi(rig_config, faults).rig

    def timeout(self, axes=None):
        raise FakeGCSError(-7)

    monkeypatch.setattr(FakeGCSDevice, "qPOS", timeout)
    assert all(math.isnan(v) for v in rig.read().nanostage)
    assert faults.reason.endswith("POS?: Timeout while receiving an answer (-7)")


def test_stop_halts_and_its_stop_error_is_not_taken_for_a_fault(controller, rig_config):
    faults = DeviceFaults()
    rig = open_pi(rig_config, faults, error_poll="1 ms").rig
    rig.stop()
    assert controller.halts == 1
    assert math.isfinite(rig.read().nanostage[0]) and faults.reason is None


def test_close_halts_and_closes_the_connection_once(controller, rig_config):
    parts = open_pi(rig_config)
    parts.close()
    parts.close()
    assert controller.closed and controller.halts == 1


def test_the_device_range_is_reported_about_the_stages_zero(controller, rig_config):
    rig = open_pi(rig_config).rig
    ranges = rig.device_travel("nanostage")
    assert [list(r) for r in ranges] == [pytest.approx([-50e-6, 50e-6])] * 3
    assert rig.device_travel("motorized") is None


def test_a_second_controller_serves_the_motorized_stage(monkeypatch, rig_config):
    nanostage = FakePIController()
    motorized = FakePIController(low=-12.5, high=12.5, velocity=25.0)
    install(monkeypatch, pi_modules({HOST: nanostage, "usb:42": motorized}))
    parts = open_pi(rig_config, motorized={"connection": {"kind": "usb", "serial": "42"},
                                           "unit": "1 mm"})
    assert parts.roles == {"nanostage", "motorized"}
    parts.rig.move("motorized", 1e-3, 0.0, 0.0)
    assert motorized.moves[-1] == pytest.approx([1.0, 0.0, 0.0])
    assert parts.rig.readbacks == {"nanostage", "motorized"}


def test_without_its_settings_the_adapter_says_what_to_add(rig_config):
    with pytest.raises(PluginError, match=re.escape("add hardware.pi to rig.yaml")):
        PIAdapter().validate(rig_config, SetupRequest(None, None, 0))


def test_without_pis_library_only_the_socket_gateway_connects(monkeypatch, rig_config):
    controller = FakePIController()
    install(monkeypatch, pi_modules({HOST: controller}, library=False))
    with pytest.raises(VendorMissing) as caught:
        open_pi(rig_config)
    assert str(caught.value).startswith("PI's GCS library was not found: install PI's GCS "
                                        "library for USB")
    assert "PIPython said: /opt/dualtip/libpi_pi_gcs2.so not found" in str(caught.value)
    open_pi(rig_config, connection={"kind": "tcpip", "host": HOST, "via": "socket"})
    assert controller.connected
