"""The ``daq`` device adapter: an NI-DAQmx device serves the ``photodiodes`` role (its
inputs) and the ``piezotube`` role (its outputs), each when configured.

Settings: rig.yaml's ``hardware.daq`` (``dualtip.supervisor.inputs.hardware.DAQSettings``):
the physical channels (the wiring docs/hardware.md assumes). The vendor library is imported
only here, when the tasks are created (extra ``dualtip[daq]``).
"""

from __future__ import annotations

import contextlib
from typing import Any

from dualtip.plugins.daq.frontend import KINDS, TERMINALS, DAQFrontEnd
from dualtip.supervisor.devices import (
    DeviceAdapter,
    Library,
    VendorMissing,
    device_faults,
    loop_clock,
)
from dualtip.supervisor.inputs.hardware import DAQSettings
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.registry import PluginError, SetupRequest
from dualtip.supervisor.rig import Clock, Parts

__all__ = ["LIBRARY", "DAQAdapter", "open_daq"]

LIBRARY = Library(
    module="nidaqmx", package="nidaqmx", extra="daq", title="NI-DAQmx",
    driver="NI's NI-DAQmx driver (python -m nidaqmx installdriver, or ni.com)")


def settings(rig: RigConfig) -> DAQSettings | None:
    return rig.hardware.daq if rig.hardware is not None else None


class DAQAdapter(DeviceAdapter):
    """Creates the DAQ's tasks (``open_daq``)."""

    name = "daq"
    library = LIBRARY

    def roles(self, rig: RigConfig) -> frozenset[str]:
        daq = settings(rig)
        if daq is None:
            return frozenset({"photodiodes", "piezotube"})
        return frozenset(role for role, given in (("photodiodes", daq.photodiodes),
                                                  ("piezotube", daq.piezotube)) if given)

    def validate(self, rig: RigConfig, request: SetupRequest) -> None:
        if settings(rig) is None:
            raise PluginError("the daq adapter needs its channels: add hardware.daq to "
                              "rig.yaml (docs/hardware.md)")

    def parts(self, rig: RigConfig, request: SetupRequest) -> Parts:
        self.validate(rig, request)
        daq = settings(rig)
        front = open_daq(daq, loop_clock(request), device_faults(request))
        return Parts(roles=self.roles(rig), rig=front, realtime=True, close=front.close,
                     identity={role: "NI-DAQmx" for role in self.roles(rig)})


def open_daq(daq: DAQSettings, clock: Clock, faults) -> DAQFrontEnd:
    """Create and start the tasks, zero the free cantilevers' deflection and put the tube at
    its zero; any refusal is one ``PluginError`` line, with the tasks closed again."""
    nidaqmx = LIBRARY.load()
    errors = LIBRARY.load("nidaqmx.errors")
    tasks: list[Any] = []
    try:
        front = _open(nidaqmx, daq, clock, faults, tasks)
        free = tuple(tip for tip, channels in (daq.photodiodes or {}).items()
                     if channels.vertical_offset is None)
        front.zero_deflection(daq.zero_samples, free)
        front.write_zero()
    except errors.DaqNotFoundError as exc:
        _close(tasks)
        raise VendorMissing(LIBRARY.driver_missing(_first_line(exc))) from None
    except errors.DaqError as exc:
        _close(tasks)
        raise PluginError(f"NI-DAQmx: {_first_line(exc)}") from None
    except BaseException:
        _close(tasks)
        raise
    return front


def _open(nidaqmx: Any, daq: DAQSettings, clock: Clock, faults, tasks: list) -> DAQFrontEnd:
    constants = LIBRARY.load("nidaqmx.constants")
    reader = writer = None
    channels: dict[tuple[str, str], int] = {}
    if daq.photodiodes is not None:
        task = nidaqmx.Task("dualtip photodiodes")
        tasks.append(task)
        terminal = getattr(constants.TerminalConfiguration, TERMINALS[daq.terminal])
        low, high = daq.input_range
        for tip in ("I", "II"):
            wiring = daq.photodiodes[tip]
            for kind in KINDS:
                physical = getattr(wiring, kind)
                if physical is None:
                    continue
                task.ai_channels.add_ai_voltage_chan(
                    physical, name_to_assign_to_channel=f"{kind} {tip}",
                    terminal_config=terminal, min_val=low, max_val=high)
                channels[tip, kind] = len(channels)
        reader = LIBRARY.load("nidaqmx.stream_readers").AnalogMultiChannelReader(task.in_stream)
        task.start()
    if daq.piezotube is not None:
        task = nidaqmx.Task("dualtip piezotube")
        tasks.append(task)
        low, high = daq.piezotube.output_range
        for axis, physical in zip("xyz", daq.piezotube.channels, strict=True):
            task.ao_channels.add_ao_voltage_chan(
                physical, name_to_assign_to_channel=f"piezotube {axis}", min_val=low,
                max_val=high)
        writers = LIBRARY.load("nidaqmx.stream_writers")
        writer = writers.AnalogMultiChannelWriter(task.out_stream, auto_start=True)
    return DAQFrontEnd(daq, reader=reader, writer=writer, tasks=tasks, channels=channels,
                       clock=clock, faults=faults)


def _close(tasks: list) -> None:
    for task in tasks:
        with contextlib.suppress(Exception):  # already failing; the first error is reported
            task.close()


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__
