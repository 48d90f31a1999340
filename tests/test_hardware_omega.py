"""The ``omega`` adapter on a stand-in of ``forcedimension_core``: bring-up, the handle's
frame, the enable ramp, the dead-man, the velocity brake, closing, and each failure's safe
state (docs/hardware.md)."""

from __future__ import annotations

import math
import re
import sys

import pytest
from dualtip.plugins.omega.adapter import LIBRARY, OmegaAdapter
from dualtip.supervisor.devices import DeviceFaults, Library, VendorMissing
from dualtip.supervisor.registry import PluginError, SetupRequest
from hardware_fakes import FakeOmega, absent_modules, install, omega_modules, with_hardware

REQUEST = SetupRequest(sim_path=None, scene=None, seed=0)


@pytest.fixture
def device(monkeypatch) -> FakeOmega:
    device = FakeOmega()
    install(monkeypatch, omega_modules(device))
    return device


def open_omega(rig_config, faults=None, **settings):
    rig = with_hardware(rig_config, roles={"haptic": "omega"}, omega=settings)
    request = REQUEST if faults is None else SetupRequest(None, None, 0,
                                                          options={"faults": faults})
    return OmegaAdapter().parts(rig, request)


def engage(handle, ticks: int) -> None:
    """Ticks of a loop: read the handle, render 1 N on x."""
    for _ in range(ticks):
        handle.position()
        handle.apply_force(1.0, 0.0, 0.0)


def test_bring_up_compensates_gravity_limits_the_force_and_enables_it(device, rig_config):
    parts = open_omega(rig_config)
    assert parts.roles == {"haptic"} and parts.realtime and parts.identity == {"haptic": "omega.3"}
    assert device.opened and device.gravity and device.enabled
    assert device.max_force == pytest.approx(3.0 * math.sqrt(3.0))
    assert device.auto_inits == 0 and device.forces[-1] == (0.0, 0.0, 0.0)


def test_an_uncalibrated_device_is_refused_and_closed_unless_calibration_is_auto(monkeypatch,
                                                                                rig_config):
    device = FakeOmega(initialized=False)
    install(monkeypatch, omega_modules(device))
    with pytest.raises(PluginError, match=re.escape("omega.3 is not calibrated: set "
                                                    "hardware.omega.calibration: auto")):
        open_omega(rig_config)
    assert device.closed and not device.enabled
    device.closed = False
    open_omega(rig_config, calibration="auto")
    assert device.auto_inits == 1 and not device.regulating and device.enabled


def test_no_device_is_one_clear_line(monkeypatch, rig_config):
    install(monkeypatch, omega_modules(FakeOmega(present=False)))
    with pytest.raises(PluginError) as caught:
        open_omega(rig_config)
    assert str(caught.value) == ("no Force Dimension device found (no device found); is it "
                                 "powered and plugged in?")


def test_without_the_package_the_adapter_says_what_to_install(monkeypatch, rig_config):
    install(monkeypatch, absent_modules("forcedimension_core", "forcedimension_core.dhd"))
    with pytest.raises(VendorMissing) as caught:
        open_omega(rig_config)
    message = str(caught.value)
    assert message.startswith("the Force Dimension SDK library was not found: ")
    assert "pip install 'dualtip[omega]'" in message and "\n" not in message


def test_a_library_whose_driver_is_missing_is_one_line_and_prints_nothing(tmp_path, monkeypatch,
                                                                          capsys):
    package = tmp_path / "fake_sdk"
    package.mkdir()
    (package / "__init__.py").write_text(
        "import sys\nsys.stderr.write('Could not find libdrd. Is it installed?\\n')\n"
        "raise ImportError('There were problems loading libdrd.')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    library = Library(module="fake_sdk", package="fake-sdk", extra="omega",
                      title=LIBRARY.title, driver=LIBRARY.driver)
    assert library.present()
    with pytest.raises(VendorMissing) as caught:
        library.load()
    assert str(caught.value).startswith("the Force Dimension SDK library was not found: "
                                        "install the Force Dimension SDK (libdrd")
    assert "There were problems loading libdrd." in str(caught.value)
    assert capsys.readouterr().err == ""
    sys.modules.pop("fake_sdk", None)


def test_the_frame_maps_device_axes_onto_the_handle_and_forces_back(device, rig_config):
    handle = open_omega(rig_config, axes=["y", "x", "z"], directions=[1, -1, 1],
                        origin=["10 mm", 0, 0], force_ramp="1 ms").haptic
    device.position = [0.02, 0.03, 0.04]
    assert handle.position() == pytest.approx((0.03, -0.01, 0.04))
    handle.apply_force(1.0, 2.0, 3.0)
    assert device.force == pytest.approx([-2.0, 1.0, 3.0])
    assert handle.rendered_force() == pytest.approx((1.0, 2.0, 3.0))


def test_the_reported_position_stays_within_the_workspace(device, rig_config):
    handle = open_omega(rig_config).haptic
    device.position = [0.2, -0.2, 0.01]
    bound = rig_config.haptic.workspace
    assert handle.position() == pytest.approx((bound[0], -bound[1], 0.01))


def test_the_force_ramps_in_over_force_ramp_after_engaging(device, rig_config):
    handle = open_omega(rig_config, force_ramp="0.5 s").haptic
    engage(handle, 600)
    rendered = [f[0] for f in device.forces[-600:]]
    assert rendered[0] == pytest.approx(1 / 500)
    assert rendered[249] == pytest.approx(0.5)
    assert rendered[499:] == [1.0] * 101


def test_releasing_the_button_zeroes_the_force_at_once_and_holds_the_position(device,
                                                                             rig_config):
    handle = open_omega(rig_config, force_ramp="10 ms").haptic
    engage(handle, 20)
    device.position = [0.01, 0.0, 0.0]
    assert handle.position() == pytest.approx((0.01, 0.0, 0.0))
    device.button = False
    device.position = [0.03, 0.02, 0.0]
    assert handle.position() == pytest.approx((0.01, 0.0, 0.0))
    assert not handle.engaged()
    handle.apply_force(1.0, 1.0, 1.0)
    assert device.force == [0.0, 0.0, 0.0]
    device.button = True
    assert handle.position() == pytest.approx((0.03, 0.02, 0.0))
    assert handle.engaged()
    handle.apply_force(1.0, 0.0, 0.0)
    assert device.force[0] == pytest.approx(0.1)


def test_above_the_brake_speed_the_device_brakes_until_the_hand_slows(device, rig_config):
    handle = open_omega(rig_config, force_ramp="1 ms", brake_speed="0.3 m/s",
                        brake_damping="10 N*s/m").haptic
    engage(handle, 2)
    device.position = [0.01, 0.0, 0.0]
    held = handle.position()
    device.velocity = [0.5, -0.1, 0.0]
    device.position = [0.02, 0.0, 0.0]
    assert handle.position() == held and not handle.engaged()
    handle.apply_force(1.0, 0.0, 0.0)
    assert device.force == pytest.approx([-3.0, 1.0, 0.0])
    device.velocity = [0.2, 0.0, 0.0]
    assert handle.position() == held
    device.velocity = [0.1, 0.0, 0.0]
    assert handle.position() == pytest.approx((0.02, 0.0, 0.0)) and handle.engaged()
    handle.apply_force(1.0, 0.0, 0.0)
    assert device.force[0] == pytest.approx(1.0)


def test_a_velocity_estimate_not_ready_yet_is_not_a_fault(device, rig_config):
    faults = DeviceFaults()
    handle = open_omega(rig_config, faults).haptic
    device.velocity_ready = False
    device.position = [0.01, 0.0, 0.0]
    assert handle.position() == pytest.approx((0.01, 0.0, 0.0))
    assert faults.reason is None


def test_a_call_the_device_refuses_mid_run_is_a_device_fault(device, rig_config):
    faults = DeviceFaults()
    handle = open_omega(rig_config, faults, force_ramp="1 ms").haptic
    engage(handle, 5)
    device.refuse = "getPosition"
    assert all(math.isnan(v) for v in handle.position())
    assert faults.reason == ("haptic device omega.3: reading the handle position failed "
                             "(communication error between the host and the device)")
    assert device.braked == 1 and device.force == [0.0, 0.0, 0.0]
    rendered = len(device.forces)
    handle.apply_force(1.0, 0.0, 0.0)
    assert len(device.forces) == rendered and not handle.engaged()


def test_close_zeroes_the_force_brakes_and_closes_once(device, rig_config):
    parts = open_omega(rig_config, force_ramp="1 ms")
    engage(parts.haptic, 5)
    parts.close()
    parts.close()
    assert device.closed and device.braked == 1 and device.force == [0.0, 0.0, 0.0]


def test_the_device_force_limit_is_configurable(device, rig_config):
    open_omega(rig_config, max_force="2 N")
    assert device.max_force == 2.0
