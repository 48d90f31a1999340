"""The photodiodes and the piezotube drive on an NI-DAQmx device, through ``nidaqmx``.

Written against ``nidaqmx.Task``: one input task holds each photodiode's channels
(``ai_channels.add_ai_voltage_chan``: sum, vertical, lateral, and the lock-in's amplitude
output), one output task the piezotube's three drives (``ao_channels.add_ao_voltage_chan``).
Both are software-timed (one sample per call, taken when the loop asks), read and written
through ``nidaqmx.stream_readers.AnalogMultiChannelReader.read_one_sample`` and
``stream_writers.AnalogMultiChannelWriter.write_one_sample`` into buffers allocated once.

What leaves as a ``Reading`` are photodiode volts; the supervisor applies Eq. 1 and Eq. 2
with rig.yaml's constants (``dualtip.supervisor.tick.signals.Sensing``):

- ``amplitude_<tip>`` = lock-in output × ``amplitude_gain`` (photodiode volts per lock-in
  volt), so that ``A = β · amplitude`` (Eq. 1);
- ``deflection_<tip>`` = vertical − ``vertical_offset`` (the free cantilever's vertical
  signal, averaged at start unless configured), so that ``F = k_n · S_n · deflection``
  (Eq. 2).

The piezotube's set-point (m) leaves as ``offset + direction · set-point / gain`` volts, kept
within ``output_range`` (a second line behind the supervisor's travel clamp; clamps are
counted in ``clamped``). Failures are device faults (the reason in ``DeviceFaults``: the
run faults on it): a read or write that raises (a timeout, a device removed), or a sum below
``min_sum`` (the laser is off the photodiode). The photodiode values are NaN from then on;
the outputs keep their last voltage (the tube holds; a step to 0 V could crash Tip II).
"""

from __future__ import annotations

import contextlib
import math
from typing import Any

import numpy as np
from dualtip.supervisor.devices import DeviceFaults
from dualtip.supervisor.inputs.hardware import DAQSettings
from dualtip.supervisor.rig import Clock, Reading

__all__ = ["TERMINALS", "DAQFrontEnd"]

TERMINALS = {"default": "DEFAULT", "rse": "RSE", "nrse": "NRSE", "diff": "DIFF"}
"""rig.yaml's ``terminal`` → ``nidaqmx.constants.TerminalConfiguration`` member."""
KINDS = ("sum", "vertical", "amplitude", "lateral")


class DAQFrontEnd:
    """Implements ``dualtip.supervisor.rig.Rig`` for the photodiodes (its ``read`` fills
    the amplitude and deflection channels, time-stamped with the loop's clock) and the
    piezotube (its ``move`` accepts ``piezotube``).

    ``reader``/``writer`` are the stream reader and writer of the open tasks (None for a
    side not configured); ``channels`` maps ``(tip, kind)`` to the input's index;
    ``offsets`` the vertical offsets per tip (V).
    """

    def __init__(self, settings: DAQSettings, *, reader: Any, writer: Any, tasks: list,
                 channels: dict[tuple[str, str], int], clock: Clock, faults: DeviceFaults):
        self._reader, self._writer, self._tasks = reader, writer, tasks
        self._clock, self._faults = clock, faults
        self._timeout = settings.timeout
        self._input = np.zeros(len(channels))
        self._reading = Reading()
        self.lateral = {"I": math.nan, "II": math.nan}
        self.clamped = 0
        self.failed = self.closed = False
        diodes = settings.photodiodes or {}
        self._channels = dict(channels)
        slot = channels.get
        self._sum = (slot(("I", "sum")), slot(("II", "sum")))
        self._amplitude = (slot(("I", "amplitude")), slot(("II", "amplitude")))
        self._vertical = (slot(("I", "vertical")), slot(("II", "vertical")))
        self._lateral = (slot(("I", "lateral")), slot(("II", "lateral")))
        self._gain = tuple(diodes[tip].amplitude_gain if tip in diodes else 1.0
                           for tip in ("I", "II"))
        self._min_sum = tuple(diodes[tip].min_sum if tip in diodes else 0.0
                              for tip in ("I", "II"))
        self.offsets = {tip: diodes[tip].vertical_offset or 0.0 for tip in diodes}
        tube = settings.piezotube
        self._output = np.zeros(3)
        if tube is not None:
            self._volts_per_m = tuple(d / g for d, g in zip(tube.directions, tube.gain,
                                                          strict=True))
            self._zero = tuple(tube.offset)
            self._range = tuple(tube.output_range)
            self._output[:] = self._zero

    @property
    def readbacks(self) -> frozenset[str]:
        """No actuator here reports its position (the piezotube is open loop)."""
        return frozenset()

    def read(self) -> Reading:
        r = self._reading
        r.t = self._clock.now()
        if self._reader is not None:
            if not self.failed:
                self._sample(r)
            if self.failed:
                r.amplitude_I = r.amplitude_II = math.nan
                r.deflection_I = r.deflection_II = math.nan
        r.fault = self._faults.reason
        return r

    def _sample(self, r: Reading) -> None:
        try:
            self._reader.read_one_sample(self._input, timeout=self._timeout)
        except Exception as exc:  # DaqError: a timeout, a device removed …
            self._fail("reading the photodiodes", exc)
            return
        v = self._input.tolist()
        s_I, s_II = self._sum
        low_I, low_II = self._min_sum
        if not (v[s_I] >= low_I and v[s_II] >= low_II):
            tip, total, low = ("I", v[s_I], low_I) if not v[s_I] >= low_I else (
                "II", v[s_II], low_II)
            self._fail(f"photodiode {tip}", f"sum {total:.3g} V below {low:g} V: the laser "
                       "is off the photodiode")
            return
        a_I, a_II = self._amplitude
        g_I, g_II = self._gain
        d_I, d_II = self._vertical
        offsets = self.offsets
        r.amplitude_I = v[a_I] * g_I
        r.amplitude_II = v[a_II] * g_II
        r.deflection_I = v[d_I] - offsets["I"]
        r.deflection_II = v[d_II] - offsets["II"]
        l_I, l_II = self._lateral
        if l_I is not None:
            self.lateral["I"] = v[l_I]
        if l_II is not None:
            self.lateral["II"] = v[l_II]

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        if actuator != "piezotube" or self._writer is None:
            raise ValueError(f"the DAQ does not drive the {actuator}")
        if self.failed:
            return
        out, scale, zero = self._output, self._volts_per_m, self._zero
        low, high = self._range
        for axis, value in ((0, x), (1, y), (2, z)):
            volts = zero[axis] + scale[axis] * value
            if not low <= volts <= high:
                self.clamped += 1
                volts = min(max(volts, low), high) if volts == volts else out[axis]
            out[axis] = volts
        try:
            self._writer.write_one_sample(out, timeout=self._timeout)
        except Exception as exc:  # DaqError: a timeout, a device removed …
            self._fail("writing the piezotube", exc)

    def stop(self) -> None:
        """The outputs keep their last voltage: the piezotube holds where it is."""

    def write_zero(self) -> None:
        """Put the piezotube at its zero (the outputs at their offsets): the supervisor's
        first piezotube set-point is zero, so it starts there."""
        if self._writer is not None:
            self._writer.write_one_sample(self._output, timeout=self._timeout)

    def zero_deflection(self, samples: int, tips: tuple[str, ...]) -> None:
        """Average ``samples`` vertical readings of each free tip in ``tips`` as its offset."""
        if not tips:
            return
        sums = dict.fromkeys(tips, 0.0)
        for _ in range(samples):
            self._reader.read_one_sample(self._input, timeout=self._timeout)
            for tip in tips:
                sums[tip] += float(self._input[self._channels[tip, "vertical"]])
        for tip in tips:
            self.offsets[tip] = sums[tip] / samples

    def close(self) -> None:
        """Stop and release the tasks (once; the outputs keep their last voltage)."""
        if self.closed:
            return
        self.closed = True
        for task in self._tasks:
            for call in (task.stop, task.close):
                with contextlib.suppress(Exception):  # closing on the way out must not raise
                    call()

    def _fail(self, what: str, why: object) -> None:
        self.failed = True
        text = str(why).strip().splitlines()
        self._faults.report("NI-DAQmx", f"{what}: {text[0] if text else type(why).__name__}")

    def __repr__(self) -> str:
        return f"DAQFrontEnd(failed={self.failed}, clamped={self.clamped})"
