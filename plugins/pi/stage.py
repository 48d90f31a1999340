"""Physik Instrumente stages (the nanostage, optionally the motorized stage) through PIPython.

Written against ``pipython.GCSDevice`` and its GCS commands. ``open_controller`` brings
one controller up in the order docs/hardware.md gives:

1. connect (``ConnectTCPIP``, ``ConnectUSB`` or ``ConnectRS232``; or PIPython's own socket
   gateway over TCP/IP) and identify it (``qIDN``); the configured axes must exist
   (``qSAI``);
2. servo on (``SVO``); referencing (``qFRF``, and ``FRF`` if configured: the stage sweeps its
   travel);
3. limits checked against rig.yaml: the stage's travel about its centre must lie within the
   controller's ``qTMN``…``qTMX``, and the closed-loop velocity (``VEL``, read back with
   ``qVEL``) must reach what the supervisor may command (``max_step`` per tick × rate), or
   the stage would lag its set-points;
4. error checking off for the loop (``errcheck``; ``ERR?`` is polled every ``error_poll``).

Per tick: ``MOV`` when the set-point changed (kept within rig.yaml's travel: a second line
behind the supervisor's clamp) and ``qPOS`` for the readback. A GCS error (raised, or
polled with ``qERR``) is a device fault: the axes are halted (``HLT``), the reason goes to
``DeviceFaults`` (the run faults on it) and the readback is NaN from then on. ``stop`` halts
(``HLT``): the servo holds the stage where it stopped.

Units and frames: the controller works in ``unit`` (m per controller unit, 1 µm for PI's
piezo controllers); the stage's axis k is ``directions[k] · (position − centre) · unit``.
"""

from __future__ import annotations

import contextlib
import math
import time
from typing import Any

from dualtip.supervisor.devices import DeviceFaults, Library, VendorMissing
from dualtip.supervisor.inputs.hardware import PIController
from dualtip.supervisor.inputs.rig_config import Stage
from dualtip.supervisor.registry import PluginError
from dualtip.supervisor.rig import Clock, Reading

__all__ = ["PIAxes", "PIRig", "connect", "open_controller"]

REFERENCE_TIME = 120.0
"""s: longest wait for a reference move (``FRF``) to complete."""


class PIAxes:
    """One stage (x, y, z) on one open PI controller, in the supervisor's metres."""

    __slots__ = ("_axes", "_centre", "_device", "_error_type", "_faults", "_high", "_low",
                 "_poll", "_sent", "_signs", "_target", "_ticks", "_unit", "actuator",
                 "closed", "failed", "identity")

    def __init__(self, device: Any, error_type: type, actuator: str, controller: PIController,
                 *, centre: list[float], travel: tuple[float, float, float], poll_ticks: int,
                 faults: DeviceFaults, identity: str = ""):
        self._device, self._error_type, self.actuator = device, error_type, actuator
        self._axes = list(controller.axes)
        self._signs = tuple(float(d) for d in controller.directions)
        self._unit = controller.unit
        self._centre = list(centre)
        half = [t / 2.0 / controller.unit for t in travel]
        self._low = [c - h for c, h in zip(centre, half, strict=True)]
        self._high = [c + h for c, h in zip(centre, half, strict=True)]
        self._poll = poll_ticks
        self._ticks = 0
        self._faults = faults
        self._target = [0.0, 0.0, 0.0]
        self._sent = [math.nan, math.nan, math.nan]
        self.identity = identity
        self.failed = self.closed = False

    def move(self, x: float, y: float, z: float) -> None:
        """``MOV`` to the set-point (m), kept within the configured travel; unchanged
        set-points are not sent again."""
        if self.failed:
            return
        target, centre, signs, unit = self._target, self._centre, self._signs, self._unit
        low, high = self._low, self._high
        target[0] = min(max(centre[0] + signs[0] * x / unit, low[0]), high[0])
        target[1] = min(max(centre[1] + signs[1] * y / unit, low[1]), high[1])
        target[2] = min(max(centre[2] + signs[2] * z / unit, low[2]), high[2])
        if target == self._sent:
            return
        try:
            self._device.MOV(self._axes, target)
        except Exception as exc:  # any refusal of the controller is a fault
            self._fail("MOV", exc)
            return
        self._sent[:] = target

    def readback(self, out: list[float]) -> None:
        """The stage's position (m) into ``out``; NaN once the controller failed."""
        if not self.failed:
            self._ticks += 1
            if self._ticks >= self._poll:
                self._ticks = 0
                self._poll_error()
        if self.failed:
            out[0] = out[1] = out[2] = math.nan
            return
        try:
            position = self._device.qPOS(self._axes)
        except Exception as exc:  # a readback that fails is a fault
            self._fail("POS?", exc)
            out[0] = out[1] = out[2] = math.nan
            return
        axes, centre, signs, unit = self._axes, self._centre, self._signs, self._unit
        out[0] = signs[0] * (position[axes[0]] - centre[0]) * unit
        out[1] = signs[1] * (position[axes[1]] - centre[1]) * unit
        out[2] = signs[2] * (position[axes[2]] - centre[2]) * unit

    def halt(self) -> None:
        """``HLT``: motion stops smoothly, the servo holds; its 'stopped' error (10) is read
        and cleared so it is not taken for a fault."""
        if self.failed:
            return
        try:
            self._device.HLT(self._axes, noraise=True)
            self._device.qERR()
        except Exception as exc:  # a halt that fails is a fault
            self._fail("HLT", exc)

    def device_travel(self) -> tuple[tuple[float, float], ...]:
        """The controller's range (TMN…TMX) per axis, m about the stage's zero."""
        low = self._device.qTMN(self._axes)
        high = self._device.qTMX(self._axes)
        ranges = []
        for k, axis in enumerate(self._axes):
            ends = sorted(self._signs[k] * (v - self._centre[k]) * self._unit
                          for v in (low[axis], high[axis]))
            ranges.append((ends[0], ends[1]))
        return tuple(ranges)

    def close(self) -> None:
        """Halt and close the connection (once; errors are ignored on the way out)."""
        if self.closed:
            return
        self.closed = True
        for call in (lambda: self._device.HLT(self._axes, noraise=True),
                     self._device.CloseConnection):
            with contextlib.suppress(Exception):  # closing on the way out must not raise
                call()

    def _poll_error(self) -> None:
        try:
            code = self._device.qERR()
        except Exception as exc:  # a controller that does not answer fails
            self._fail("ERR?", exc)
            return
        if code:
            self._fail("ERR?", self._error_type(code))

    def _fail(self, command: str, exc: BaseException) -> None:
        self.failed = True
        self._faults.report(f"{self.actuator} (PI {self.identity})".replace(" ()", ""),
                            f"{command}: {exc}")
        with contextlib.suppress(Exception):  # already failing; the fault is reported
            self._device.HLT(self._axes, noraise=True)

    def __repr__(self) -> str:
        return f"PIAxes({self.actuator!r}, {self.identity!r}, failed={self.failed})"


class PIRig:
    """Implements ``dualtip.supervisor.rig.Rig`` for the stages on PI controllers: ``read``
    fills the readbacks of its stages (the other fields stay as they are), time-stamped with
    the loop's clock; ``move`` accepts its actuators only."""

    def __init__(self, stages: dict[str, PIAxes], clock: Clock, faults: DeviceFaults):
        self.stages = stages
        self._nanostage = stages.get("nanostage")
        self._motorized = stages.get("motorized")
        self._movers = {name: stage.move for name, stage in stages.items()}
        self._clock, self._faults = clock, faults
        self._reading = Reading()

    @property
    def readbacks(self) -> frozenset[str]:
        """The actuators whose readback follows their set-points."""
        return frozenset(self.stages)

    def read(self) -> Reading:
        r = self._reading
        r.t = self._clock.now()
        if self._nanostage is not None:
            self._nanostage.readback(r.nanostage)
        if self._motorized is not None:
            self._motorized.readback(r.motorized)
        r.fault = self._faults.reason
        return r

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        mover = self._movers.get(actuator)
        if mover is None:
            raise ValueError(f"no PI controller drives the {actuator}")
        mover(x, y, z)

    def stop(self) -> None:
        for stage in self.stages.values():
            stage.halt()

    def device_travel(self, actuator: str):
        """The controller's range of ``actuator`` per axis (m about its zero), or None."""
        stage = self.stages.get(actuator)
        return None if stage is None else stage.device_travel()

    def close(self) -> None:
        for stage in self.stages.values():
            stage.close()


def connect(pipython: Any, controller: PIController, socket_gateway: Any = None) -> Any:
    """A connected ``GCSDevice`` (``socket_gateway``: PIPython's ``PISocket`` class)."""
    link = controller.connection
    if link.kind == "tcpip" and link.via == "socket":
        return pipython.GCSDevice(gateway=socket_gateway(host=link.host, port=link.port))
    device = pipython.GCSDevice()
    if link.kind == "tcpip":
        device.ConnectTCPIP(ipaddress=link.host, ipport=link.port)
    elif link.kind == "usb":
        device.ConnectUSB(serialnum=link.serial)
    else:
        device.ConnectRS232(comport=link.port, baudrate=link.baudrate)
    return device


def _where(controller: PIController) -> str:
    link = controller.connection
    if link.kind == "tcpip":
        return f"TCP/IP {link.host}:{link.port}"
    if link.kind == "usb":
        return f"USB {link.serial}"
    return f"RS-232 {link.port}"


def open_controller(pipython: Any, actuator: str, controller: PIController, stage: Stage, *,
                    rate: float, faults: DeviceFaults, socket_gateway: Any = None,
                    library: Library | None = None) -> PIAxes:
    """Connect and bring one controller up (module docstring, steps 1–4); any refusal is one
    ``PluginError`` line, with the connection closed again. PI's GCS library missing (the
    ``OSError`` PIPython raises for it) is ``library``'s missing driver."""
    where = f"the {actuator}'s PI controller ({_where(controller)})"
    try:
        device = connect(pipython, controller, socket_gateway)
    except OSError as exc:
        if library is not None and type(exc) is OSError and str(exc).endswith(" not found"):
            raise VendorMissing(library.driver_missing(str(exc))) from None
        raise PluginError(f"cannot connect to {where}: {exc}") from None
    except Exception as exc:  # no controller, a wrong address, a GCS error …
        raise PluginError(f"cannot connect to {where}: {exc}") from None
    try:
        identity = " ".join(str(device.qIDN()).split())
        device.timeout = max(1, round(controller.timeout * 1e3))
        _bring_up(device, actuator, controller, stage, rate, where)
        centre = _centre(device, controller, stage, where)
        code = device.qERR()
        if code:
            raise PluginError(f"{where} reports error {pipython.GCSError(code)}")
        device.errcheck = False
    except PluginError:
        _close_quietly(device)
        raise
    except Exception as exc:  # a GCS error while bringing it up
        _close_quietly(device)
        raise PluginError(f"{where}: {exc}") from None
    poll = max(1, round(controller.error_poll * rate))
    return PIAxes(device, pipython.GCSError, actuator, controller, centre=centre,
                  travel=stage.travel, poll_ticks=poll, faults=faults, identity=identity)


def _bring_up(device: Any, actuator: str, controller: PIController, stage: Stage,
              rate: float, where: str) -> None:
    axes = list(controller.axes)
    available = [str(a) for a in device.qSAI()]
    missing = [a for a in axes if a not in available]
    if missing:
        raise PluginError(f"{where} has no axis {', '.join(missing)} (it has "
                          f"{', '.join(available) or 'none'})")
    device.SVO(axes, [True, True, True])
    if controller.reference != "none":
        _reference(device, controller, where)
    if controller.velocity is not None:
        device.VEL(axes, [controller.velocity / controller.unit] * 3)
    velocity = device.qVEL(axes)
    needed = stage.max_step * rate
    for axis in axes:
        have = float(velocity[axis]) * controller.unit
        if have < needed * (1.0 - 1e-9):
            raise PluginError(
                f"{where}: axis {axis} moves at {have * 1e6:g} µm/s, below the "
                f"{needed * 1e6:g} µm/s the supervisor may command (max_step × rate): the "
                "stage would lag its set-points; raise velocity in hardware.pi")


def _reference(device: Any, controller: PIController, where: str) -> None:
    axes = list(controller.axes)
    referenced = device.qFRF(axes)
    pending = [a for a in axes if not referenced[a]]
    if not pending:
        return
    if controller.reference == "require":
        raise PluginError(
            f"{where}: axes {', '.join(pending)} are not referenced; set reference: auto in "
            "hardware.pi (the stage then sweeps its travel: retract the tips) or reference "
            "them with PI's software")
    device.FRF(pending)
    deadline = time.monotonic() + REFERENCE_TIME
    while not device.IsControllerReady():
        if time.monotonic() > deadline:
            raise PluginError(f"{where}: referencing did not finish in {REFERENCE_TIME:g} s")
        time.sleep(0.05)
    referenced = device.qFRF(pending)
    failed = [a for a in pending if not referenced[a]]
    if failed:
        raise PluginError(f"{where}: referencing axes {', '.join(failed)} failed")


def _centre(device: Any, controller: PIController, stage: Stage, where: str) -> list[float]:
    """The controller position of the stage's zero (controller units), after checking that
    the stage's travel about it lies within the controller's range."""
    axes = list(controller.axes)
    low, high = device.qTMN(axes), device.qTMX(axes)
    unit = controller.unit
    centre = []
    for k, axis in enumerate(axes):
        lo, hi = float(low[axis]), float(high[axis])
        mid = (lo + hi) / 2.0 if controller.centre is None else controller.centre[k] / unit
        half = stage.travel[k] / 2.0 / unit
        if mid - half < lo - 1e-9 * abs(lo) or mid + half > hi + 1e-9 * abs(hi):
            raise PluginError(
                f"{where}: rig.yaml's travel on {'xyz'[k]} ({stage.travel[k] * 1e6:g} µm about "
                f"{mid * unit * 1e6:g} µm) exceeds the controller's range of axis {axis} "
                f"({lo * unit * 1e6:g} to {hi * unit * 1e6:g} µm)")
        centre.append(mid)
    return centre


def _close_quietly(device: Any) -> None:
    with contextlib.suppress(Exception):  # already failing; the first error is reported
        device.CloseConnection()
