"""What a hardware adapter declares: the vendor library it needs, the roles it serves, and
how its devices report a fault.

A *device adapter* is a rig adapter (hook ``dualtip_rig_adapters``) that serves some of the
rig's ``ROLES`` only — a haptic device, a stage controller, a DAQ. Called alone (``--rig
omega``) it says so in one line; the composite adapter ``rig`` calls its ``parts`` and
assembles a ``Setup`` from several (``--rig omega+sim``, or rig.yaml's ``hardware:``
section). A lab's own adapter may be a device adapter (subclass ``DeviceAdapter``) or a
plain one returning a whole ``Setup``.

Vendor libraries are optional extras (``pip install 'dualtip[omega]'``) imported only when a
device is opened; a missing one is one clear line (``VendorMissing``, a ``PluginError``:
``dualtip`` exits 2), never a traceback.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import io
import logging
import sys
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from dualtip.supervisor.registry import PluginError, SetupRequest
from dualtip.supervisor.rig import Clock, Parts, Setup

__all__ = ["DeviceAdapter", "DeviceFaults", "Library", "VendorMissing", "device_faults",
           "loop_clock"]

log = logging.getLogger("dualtip.devices")


class VendorMissing(PluginError):
    """A vendor's Python package or driver is not installed (one line, exit 2)."""


@dataclass(frozen=True, slots=True)
class Library:
    """An optional vendor library behind an extra.

    ``module`` is its import name, ``package`` its pip distribution, ``extra`` the dualtip
    extra naming it; ``title`` names it in messages ("the Force Dimension SDK") and
    ``driver`` says what the vendor installs beside the package.
    """

    module: str
    package: str
    extra: str
    title: str
    driver: str

    def present(self) -> bool:
        """True when the Python package is importable (found, not imported: no driver is
        loaded, nothing is printed)."""
        if self.module in sys.modules:
            return sys.modules[self.module] is not None
        try:
            return importlib.util.find_spec(self.module) is not None
        except (ImportError, ValueError):
            return False

    def load(self, name: str | None = None) -> ModuleType:
        """Import ``name`` (default: the library itself), silencing what it prints while it
        looks for its driver; raise ``VendorMissing`` in one line when it cannot."""
        name = name or self.module
        printed = io.StringIO()
        try:
            with contextlib.redirect_stderr(printed), contextlib.redirect_stdout(printed):
                return importlib.import_module(name)
        except ImportError as exc:
            root = self.module.split(".")[0]
            if isinstance(exc, ModuleNotFoundError) and (exc.name or "").split(".")[0] == root:
                raise VendorMissing(self.not_installed()) from None
            said = (str(exc) or printed.getvalue()).strip().splitlines()
            raise VendorMissing(self.driver_missing(said[0] if said else "")) from None

    def not_installed(self) -> str:
        return (f"{self.title} library was not found: {self.package} is not installed "
                f"(pip install 'dualtip[{self.extra}]'), and it needs {self.driver}; "
                "see docs/hardware.md")

    def driver_missing(self, said: str = "") -> str:
        detail = f" ({self.package} said: {said})" if said else ""
        return (f"{self.title} library was not found: install {self.driver}; "
                f"see docs/hardware.md{detail}")


class DeviceFaults:
    """The first device fault of a rig, shared by its devices.

    A device ``report``s once, when it fails (the message is formatted then, never on a
    healthy tick); the rig copies ``reason`` into every ``Reading.fault`` and the
    interlocks fault on it before any coupling runs.
    """

    __slots__ = ("reason",)

    def __init__(self):
        self.reason: str | None = None

    def report(self, device: str, reason: str) -> None:
        if self.reason is None:
            self.reason = f"{device}: {reason}"
            log.warning("device fault: %s", self.reason)


def loop_clock(request: SetupRequest) -> Clock:
    """The clock the composite adapter runs the loop on (``request.options['clock']``), or a
    wall clock of the device's own when it is built alone (tests, a lab's script)."""
    clock = request.options.get("clock")
    if clock is None:
        from dualtip.supervisor.tick.loop import WallClock

        clock = WallClock()
    return clock


def device_faults(request: SetupRequest) -> DeviceFaults:
    """The rig's shared fault latch (``request.options['faults']``), or a new one."""
    faults = request.options.get("faults")
    return DeviceFaults() if faults is None else faults


class DeviceAdapter:
    """Base of a rig adapter that serves some of the ``ROLES`` only.

    Subclasses set ``name`` and ``library`` and implement ``roles`` (which roles the
    configuration lets it serve), ``validate`` (checks its settings without touching
    hardware; raises ``InputError``) and ``parts`` (opens the devices; on any failure it
    closes what it opened and raises ``PluginError`` in one line).
    """

    name = "device"
    library: Library | None = None

    def roles(self, rig: Any) -> frozenset[str]:
        raise NotImplementedError

    def validate(self, rig: Any, request: SetupRequest) -> None:
        """Nothing to check by default."""

    def parts(self, rig: Any, request: SetupRequest) -> Parts:
        raise NotImplementedError

    def __call__(self, rig: Any, request: SetupRequest) -> Setup:
        served = ", ".join(sorted(self.roles(rig)))
        raise PluginError(
            f"rig adapter {self.name!r} serves {served} only: combine it with adapters for the "
            f"rest (e.g. --rig {self.name}+sim), or name it in rig.yaml's hardware: roles "
            "and use --rig rig")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
