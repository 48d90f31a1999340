"""Recording a run: the glue between the loop, the machine and the ``Recorder``.

Per tick it appends the measurements, set-points, handle position and haptic force (one
tuple, ≈ 1 µs); per event the transition and, when a guide is fitted, its contact points
and fit; operator commands are recorded as events from source ``operator`` (what the
replay adapter feeds back). For the replay's view (``dualtip view``) it also keeps a
keyframe of the supervisor's belief (``dualtip.supervisor.records.belief``) at the end of
each tick in which an event fired, a fit was accepted or a clamp first reported (a few
``len`` calls a tick watch for the last two), and each contact point as its collector keeps
it (a count compared a tick). The file flushes at least once a wall-clock second: on the
loop's thread in the tick on a virtual clock; on the wall clock the writer process writes
it, and what the loop's thread sends it (the new table rows, pickled) is sent between ticks,
only in the time left before the next deadline (``Loop.idlers``, ``Recorder.idle``).

Recording degrades, it never stops the run: the first ``OSError`` while writing (a full
disk, ENOSPC; a vanished mount) stops the recording with one warning on stderr naming the
error and the ticks kept; the file stays as it was after its last complete flush (readable:
``dualtip.supervisor.records.hdf5``), and the run goes on unrecorded. ``failure`` keeps the
warning (the run summary's ``recording``).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from dualtip.supervisor.inputs.yaml_lines import load_yaml
from dualtip.supervisor.records.belief import capture
from dualtip.supervisor.records.hdf5 import Recorder, idle_margin, package_versions

__all__ = ["HANDS", "OPERATOR", "RunRecorder", "couplings_label", "run_metadata"]

OPERATOR = "operator"
"""Event source of commands given by the operator (confirm, again, abort, …)."""
HANDS = "hands"
"""Event source of what the operator's hands did at the rig (``place``, ``jog II x -2e-06``;
not replayed as commands: a replay's readbacks already hold what they moved)."""


def couplings_label(phase) -> str:
    """Active couplings of a phase as one string, e.g. ``x:AmplitudeX(...) y:GraspLineY(...)``."""
    if phase is None or not phase.couplings:
        return "none"
    axes = "xyz"
    return " ".join(f"{axes[axis]}:{coupling!r}" for axis, coupling in phase.couplings)


def run_metadata(run, argv: list[str] | None = None) -> dict[str, Any]:
    """What a recording keeps about how the run was made (protocol and config as loaded)."""
    loaded = run.loaded
    sim_data, _ = load_yaml(loaded.sim_path) if loaded.sim_path.exists() else ({}, {})
    return {
        "protocol": loaded.protocol.model_dump(mode="json"),
        "protocol_path": str(loaded.path),
        "rig_config": loaded.rig.model_dump(mode="json"),
        "rig_config_path": str(loaded.rig_path),
        "sim_config": sim_data,
        "sim_config_path": str(loaded.sim_path),
        "seed": run.seed,
        "rig_adapter": run.adapter,
        "argv": list(sys.argv if argv is None else argv),
        "versions": package_versions(),
        "start_time": dt.datetime.now(dt.UTC).isoformat(),
    }


class _RecordingConsole:
    """Passes the console through, recording every command the operator gives, and what
    the operator's hands did at the rig when the console tells (``take_actions``: the
    page's coarse jogs and placing, source ``HANDS``)."""

    def __init__(self, console, recorder: RunRecorder):
        self._console, self._recorder = console, recorder
        self._actions = getattr(console, "take_actions", None)

    def show(self, state: str, prompt: str, display=None) -> None:
        self._console.show(state, prompt, display)

    def poll(self) -> str | None:
        command = self._console.poll()
        if command is not None:
            self._recorder.recorder.event(self._recorder.t, command, OPERATOR, "")
        if self._actions is not None:
            for action in self._actions():
                self._recorder.recorder.event(self._recorder.t, action, HANDS, "")
        return command

    def __getattr__(self, name: str):
        return getattr(self._console, name)


class RunRecorder:
    """Records one prepared run into ``path`` (refuses an existing file unless ``force``)."""

    def __init__(self, run, path: str | Path, *, force: bool = False,
                 argv: list[str] | None = None, background: bool | None = None):
        """``background``: write through the recorder's writer process (default: when the
        run's clock is the wall clock; on a virtual clock the loop's thread writes)."""
        # the supervisor, not the run: this recorder observes the loop, and the run holds its
        # evaluator (the simulator's truth)
        self.supervisor = run.supervisor
        self._loop = run.loop
        self._dirty = True
        """Whether the belief may have changed since the last keyframe."""
        self._task = -1
        self._fits: dict = {}
        self._collectors: dict = {}
        self._counts: dict[str, int] = {}
        self._reports = run.loop.safety.reports
        self._seen = (0, 0)
        """(fits, clamp reports) at the last keyframe."""
        self.recorder = Recorder(path, metadata=run_metadata(run, argv), force=force,
                                 chunk_ticks=1024,
                                 background=(getattr(run.setup.clock, "realtime", False)
                                             if background is None else background))
        self.t = 0.0
        self.failure: str | None = None
        """Why the recording stopped early, or None."""
        self._state = 0
        self._couplings = 0
        run.setup.console = _RecordingConsole(run.setup.console, self)
        run.supervisor.console = run.setup.console
        self._margin = idle_margin(run.loop.dt)
        """s of each idle's time left unused (``Recorder.idle``)."""
        self._flushes = not self.recorder.background
        """Whether the tick flushes (the loop's thread writes) or the idle sends (``idle``)."""
        run.loop.observers.append(self.tick)
        run.loop.idlers.append(self.idle)
        run.event_observers.append(self.event)

    def _codes(self) -> None:
        sup = self.supervisor
        self._state = self.recorder.code(sup.state)
        self._couplings = self.recorder.code(couplings_label(sup.phase))

    def _stop(self, exc: OSError) -> None:
        """Stop recording after a write failed: one warning, nothing more is written."""
        self.failure = (f"recording {str(self.recorder.path)!r} stopped at t = {self.t:.3f} s: "
                        f"{exc}; it keeps the first {self.recorder.flushed_ticks} ticks")
        print(f"dualtip: warning: {self.failure}", file=sys.stderr, flush=True)

    def tick(self, reading, sig, handle, cmd) -> None:
        """Tick observer: one row per tick."""
        if self.failure is not None:
            return
        self.t = reading.t
        setpoints = self.supervisor.run.setpoints
        n, p = setpoints["nanostage"], setpoints["piezotube"]
        r, m, f = reading.nanostage, reading.motorized, cmd.force
        try:
            self.recorder.append_tick(
                (reading.t, handle[0], handle[1], handle[2], n[0], n[1], n[2], r[0], r[1], r[2],
                 p[0], p[1], p[2], sig.amplitude_I, sig.amplitude_II, sig.force_I, sig.force_II,
                 f[0], f[1], f[2], m[0], m[1], m[2]),
                self._state, self._couplings)
            self._watch(reading.t)
            if self._flushes:
                self.recorder.maybe_flush()
        except OSError as exc:
            self._stop(exc)

    def idle(self, spare: float) -> None:
        """Between ticks, ``spare`` s before the next deadline: the writer process is sent
        what to write where there is time (``Recorder.idle``)."""
        if self.failure is not None:
            return
        try:
            self.recorder.idle(spare, self._margin)
        except OSError as exc:
            self._stop(exc)

    def _watch(self, t: float) -> None:
        """The contact points kept this tick; a keyframe when the belief may have changed."""
        for tip, collector in self._collectors.items():
            count = collector.count
            seen = self._counts.get(tip, 0)
            if count != seen:
                start = seen if count > seen else 0  # fewer: a new exploration
                for index, point in enumerate(collector.points[start:count].tolist(), start):
                    self.recorder.contact(t, self._task, tip, index, point)
                self._counts[tip] = count
        if self._dirty or (len(self._fits), len(self._reports)) != self._seen:
            self._keyframe(t)

    def _keyframe(self, t: float) -> None:
        sup = self.supervisor
        self.recorder.keyframe(t, capture(sup, self._loop))
        context = sup.run
        if context.current != self._task:
            self._task, self._counts = context.current, {}
        if context.current < len(context.tasks):
            task = context.tasks[context.current]
            self._fits, self._collectors = task.fits, task.collectors
        else:
            self._fits, self._collectors = {}, {}
        self._seen = (len(self._fits), len(self._reports))
        self._dirty = False

    def event(self, t: float, event: str, source: str, dest: str) -> None:
        """Event observer: the transition, and the guide when one was fitted."""
        if self.failure is not None:
            return
        self.recorder.event(t, event, source, dest)
        self._dirty = True
        self._codes()
        if event == "guided":
            self._guide(t, dest)

    def _guide(self, t: float, dest: str) -> None:
        task = self.supervisor.run.task
        tip = "II" if ".alignII." in dest else "I"
        collector, fit = task.collectors.get(tip), task.fits.get(tip)
        if collector is None:
            return
        self.recorder.guide(tip, t, collector.points, collector.amplitudes, _fit_dict(fit))

    def close(self, summary: Mapping[str, Any]) -> None:
        """Write the rest and the summary (with the failure, if the recording stopped); the
        writer process is stopped whatever happened."""
        try:
            if self.failure is None:
                try:
                    self.recorder.keyframe(self.t, capture(self.supervisor, self._loop))
                    self.recorder.close(summary)
                except OSError as exc:
                    self._stop(exc)
        finally:
            self.recorder.abandon()


def _fit_dict(fit) -> dict[str, Any] | None:
    if fit is None:
        return None
    data = dataclasses.asdict(fit)
    return {"centre_m": list(data.pop("centre")), "radius_m": data.pop("radius"),
            "y0_m": data.pop("y0"), **data}
