"""A Force Dimension haptic device (Omega class) as the supervisor's handle.

Written against ``forcedimension_core`` (the Python bindings of Force Dimension's SDK): the
``dhd`` module renders forces and reads the handle, ``drd`` checks and performs the
calibration. ``open_handle`` brings the device up in the order docs/hardware.md gives:

1. ``drd.open`` / ``drd.openID`` — no device: one clear line;
2. calibration: ``drd.isInitialized``, then ``drd.autoInit`` or ``drd.checkInit`` as
   configured (the device moves by itself: hands off);
3. ``dhd.setGravityCompensation`` (and ``dhd.setEffectorMass``), ``dhd.setMaxForce``;
4. zero force, ``dhd.enableForce``.

Device-level safety, on top of the supervisor's ±3 N clamp (``dualtip.supervisor.tick.safety``):

- **dead-man**: while the handle's button is not pressed the device renders zero force and
  the position it reports stays where it was (the actuators do not follow the hand); the
  composite adapter pauses the run (actuators held) and resumes it once the button is
  pressed again;
- **enable ramp**: after each engagement the rendered force ramps from 0 to 1 × the
  supervisor's over ``force_ramp`` (s), counted in ticks;
- **velocity brake**: above ``brake_speed`` (m/s, largest axis of ``dhd.getLinearVelocity``)
  the device renders viscous braking only (``−brake_damping · v``, within the force limit)
  and reports itself disengaged (the run pauses) until the speed is below half of it;
- **close**: ``close`` zeroes the force, puts the device in BRAKE mode (``dhd.stop``) and
  closes it; the composite adapter calls it on every exit path;
- a call the device refuses (USB unplugged …) is a device fault: zero force, the reason in
  ``DeviceFaults`` (the run faults on it), NaN positions from then on.

Frames: the handle's axis k is ``directions[k] ·`` (device axis ``axes[k]`` − its ``origin``),
kept within ±``haptic.workspace``; forces go back through the same map. The displacement
scaling ``alpha_d`` stays in the supervisor.
"""

from __future__ import annotations

import contextlib
import math
from typing import Any

from dualtip.supervisor.devices import DeviceFaults
from dualtip.supervisor.inputs.hardware import OmegaSettings
from dualtip.supervisor.inputs.rig_config import Haptic as HapticConfig
from dualtip.supervisor.registry import PluginError

__all__ = ["OmegaHandle", "open_handle"]

NAN3 = (math.nan, math.nan, math.nan)
_INDEX = {"x": 0, "y": 1, "z": 2}


class OmegaHandle:
    """Implements ``dualtip.supervisor.rig.Haptic`` and ``ForceReadback`` on an open device.

    ``dhd`` is ``forcedimension_core.dhd`` (or a stand-in with its signatures), ``device``
    the open device's ID; ``dt`` the loop's period (s) the enable ramp counts in;
    ``timeout_error`` the SDK's error number for a velocity estimate not ready yet; ``drd``
    (``forcedimension_core.drd``) closes a device it opened.
    """

    __slots__ = (
        "_axes",
        "_bound",
        "_braking",
        "_button",
        "_damping",
        "_dhd",
        "_drd",
        "_failed",
        "_faults",
        "_held",
        "_id",
        "_limit",
        "_origin",
        "_out",
        "_pressed",
        "_ramp",
        "_raw",
        "_release",
        "_scale",
        "_signs",
        "_speed",
        "_timeout_error",
        "_v",
        "closed",
        "name",
    )

    def __init__(self, dhd: Any, device: int, settings: OmegaSettings, haptic: HapticConfig,
                 *, dt: float, faults: DeviceFaults, timeout_error: int, name: str = "",
                 drd: Any = None):
        self._dhd, self._drd, self._id, self.name = dhd, drd, device, name
        self._axes = tuple(_INDEX[axis] for axis in settings.axes)
        self._signs = tuple(float(d) for d in settings.directions)
        self._origin = tuple(settings.origin)
        self._bound = tuple(haptic.workspace)
        self._limit = haptic.force_limit
        self._button = settings.button
        self._ramp = dt / settings.force_ramp
        self._speed = settings.brake_speed
        self._release = settings.brake_speed / 2.0
        self._damping = settings.brake_damping
        self._faults, self._timeout_error = faults, timeout_error
        self._raw = [0.0, 0.0, 0.0]
        self._v = [0.0, 0.0, 0.0]
        self._out = [0.0, 0.0, 0.0]
        self._held = (0.0, 0.0, 0.0)
        self._scale = 0.0
        self._pressed = self._braking = self._failed = self.closed = False

    def engaged(self) -> bool:
        """True while the operator holds the button and the device is neither braking nor
        failed: the handle may drive the actuators."""
        return self._pressed and not self._braking and not self._failed

    def position(self) -> tuple[float, float, float]:
        if self._failed:
            return NAN3
        dhd, device, raw = self._dhd, self._id, self._raw
        if dhd.getPosition(raw, device) < 0:
            return self._fail("reading the handle position")
        pressed = dhd.getButton(self._button, device)
        if pressed < 0:
            return self._fail("reading the dead-man button")
        self._pressed = pressed == 1
        if dhd.getLinearVelocity(self._v, device) < 0:
            if dhd.errorGetLast() != self._timeout_error:
                return self._fail("reading the handle velocity")
        else:
            v = self._v
            speed = max(abs(v[0]), abs(v[1]), abs(v[2]))
            if speed > self._speed:
                self._braking = True
            elif self._braking and speed < self._release:
                self._braking = False
        if not (self._pressed and not self._braking):
            return self._held
        a, s, o, b = self._axes, self._signs, self._origin, self._bound
        x = s[0] * (raw[a[0]] - o[a[0]])
        y = s[1] * (raw[a[1]] - o[a[1]])
        z = s[2] * (raw[a[2]] - o[a[2]])
        self._held = (min(max(x, -b[0]), b[0]), min(max(y, -b[1]), b[1]),
                      min(max(z, -b[2]), b[2]))
        return self._held

    def apply_force(self, fx: float, fy: float, fz: float) -> None:
        if self._failed:
            return
        out, limit = self._out, self._limit
        if self._braking:
            v, b = self._v, self._damping
            out[0] = min(max(-b * v[0], -limit), limit)
            out[1] = min(max(-b * v[1], -limit), limit)
            out[2] = min(max(-b * v[2], -limit), limit)
            self._scale = 0.0
        elif not self._pressed:
            out[0] = out[1] = out[2] = 0.0
            self._scale = 0.0
        else:
            scale = self._scale
            if scale < 1.0:
                scale = self._scale = min(1.0, scale + self._ramp)
            a, s = self._axes, self._signs
            out[a[0]] = s[0] * min(max(fx * scale, -limit), limit)
            out[a[1]] = s[1] * min(max(fy * scale, -limit), limit)
            out[a[2]] = s[2] * min(max(fz * scale, -limit), limit)
        if self._dhd.setForce(out, self._id) < 0:
            self._fail("setting the force")

    def rendered_force(self) -> tuple[float, float, float]:
        """The force the device applies now (``dhd.getForce``), N, in the handle's frame."""
        if self._failed:
            return NAN3
        device_force = [0.0, 0.0, 0.0]
        if self._dhd.getForce(device_force, self._id) < 0:
            return self._fail("reading the rendered force")
        a, s = self._axes, self._signs
        return (s[0] * device_force[a[0]], s[1] * device_force[a[1]],
                s[2] * device_force[a[2]])

    def close(self) -> None:
        """Zero force, BRAKE mode, close the device (once; errors are ignored: this runs on
        the way out, whatever happened)."""
        if self.closed:
            return
        self.closed = True
        dhd, device = self._dhd, self._id
        closer = dhd if self._drd is None else self._drd
        for call in (lambda: dhd.setForce([0.0, 0.0, 0.0], device), lambda: dhd.stop(device),
                     lambda: closer.close(device)):
            with contextlib.suppress(Exception):  # closing on the way out must not raise
                call()

    def _fail(self, what: str) -> tuple[float, float, float]:
        """A refused call: stop rendering, report why (once), NaN positions from now on."""
        self._failed = True
        dhd = self._dhd
        self._faults.report(f"haptic device {self.name}".rstrip(),
                            f"{what} failed ({dhd.errorGetLastStr()})")
        with contextlib.suppress(Exception):  # already failing; the fault is reported
            dhd.setForce([0.0, 0.0, 0.0], self._id)
            dhd.stop(self._id)
        return NAN3

    def __repr__(self) -> str:
        return (f"OmegaHandle({self.name!r}, engaged={self.engaged()}, "
                f"ramp={self._scale:.2f}, braking={self._braking})")


def open_handle(dhd: Any, drd: Any, settings: OmegaSettings, haptic: HapticConfig, *,
                dt: float, faults: DeviceFaults, timeout_error: int) -> OmegaHandle:
    """Open, calibrate and enable the device (module docstring, steps 1–4); any refusal is
    one ``PluginError`` line, with the device closed again."""
    device = drd.open() if settings.device is None else drd.openID(settings.device)
    if device < 0:
        which = "" if settings.device is None else f" at index {settings.device}"
        raise PluginError(f"no Force Dimension device found{which} ({dhd.errorGetLastStr()}); "
                          "is it powered and plugged in?")
    name = dhd.getSystemName(device) or "Force Dimension device"
    handle = OmegaHandle(dhd, device, settings, haptic, dt=dt, faults=faults,
                         timeout_error=timeout_error, name=name, drd=drd)
    try:
        _calibrate(dhd, drd, device, settings.calibration, name)
        if drd.isRunning(device):
            _check(dhd, drd.stop(True, device), name, "leaving robotic regulation")
        _check(dhd, dhd.setGravityCompensation(settings.gravity_compensation, device), name,
               "gravity compensation")
        if settings.effector_mass is not None:
            _check(dhd, dhd.setEffectorMass(settings.effector_mass, device), name,
                   "setting the end effector's mass")
        limit = settings.max_force or haptic.force_limit * math.sqrt(3.0)
        _check(dhd, dhd.setMaxForce(limit, device), name, "setting the force limit")
        _check(dhd, dhd.setForce([0.0, 0.0, 0.0], device), name, "zeroing the force")
        _check(dhd, dhd.enableForce(True, device), name, "enabling forces")
    except BaseException:
        handle.close()
        raise
    return handle


def _calibrate(dhd: Any, drd: Any, device: int, mode: str, name: str) -> None:
    if mode == "check":
        _check(dhd, drd.checkInit(device), name, "calibration check (drdCheckInit)")
    elif not drd.isInitialized(device):
        if mode == "require":
            raise PluginError(
                f"{name} is not calibrated: set hardware.omega.calibration: auto in rig.yaml "
                "(the device then moves by itself: hands off) or calibrate it with Force "
                "Dimension's tools")
        _check(dhd, drd.autoInit(device), name, "calibration (drdAutoInit)")


def _check(dhd: Any, status: int, name: str, what: str) -> None:
    if status < 0:
        raise PluginError(f"{name}: {what} failed ({dhd.errorGetLastStr()})")
