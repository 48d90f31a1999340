"""The run recorder: every tick, event and guide fit of a run, in one HDF5 file.

The loop calls :meth:`Recorder.append_tick` once per tick. That call only writes into a
preallocated NumPy buffer (≈ 1 µs, see the costs below); h5py is touched only by
:meth:`Recorder.flush`, which :meth:`Recorder.maybe_flush` triggers once
``flush_interval_s`` of the injected clock has passed, and which ``append_tick`` triggers
when ``buffer_ticks`` ticks are waiting (so no tick is ever dropped).

Crash safety. A process killed with SIGKILL must leave a file that plain
``h5py.File(path, "r")`` opens and that holds every tick up to the last flush. Measured
here (h5py 3.16, HDF5 2.0), with kills landing inside HDF5 calls:

- SWMR (``libver="latest"``, ``swmr_mode = True``): 30 of 30 killed files refused a plain
  open ("file is already open for write ... h5clear"): the superblock's consistency flag
  stays set. Not used; the file keeps the default (earliest) format, which has no flag.
- Appending to one compressed dataset and flushing, whether the file stays open
  (``File.flush()``: 16 of 750 kills) or is closed and reopened at each flush (33 of 300
  with 1024-tick chunks): ticks flushed *before* the kill became unreadable ("filter
  returned failure during read"). Each flush recompresses the partial last chunk into a
  bigger block; HDF5 frees the old block and may hand the same space to the next chunk
  while the index on disk still points there.

So the recorder never rewrites a compressed chunk. ``/ticks`` (LZF, shuffled) only ever
receives whole chunks, each written once; the ticks after the last whole chunk (fewer
than ``chunk_ticks``) go to ``/ticks_tail``, a fixed-size uncompressed contiguous dataset
rewritten in place. Each row carries its 1-based tick number twice, first (``tick``) and
last (``tick_end``), so a reader keeps ``/ticks`` while the numbers run 1, 2, 3, ... and
continues with the matching rows of ``/ticks_tail``; a row torn by a kill has two
different numbers and is dropped. The file is closed between flushes, and a flush uses
separate open–write–close sessions, in order: labels, events and guides; whole chunks;
the tail. A tail row is only overwritten once the tick it held is in a closed whole chunk.
After :meth:`Recorder.close` every tick is in ``/ticks``. Killed the same way, 0 of 550
recorders lost or corrupted a flushed tick (200 with 1024-tick chunks, 200 with 4096, 150
with 64, the last splitting HDF5's chunk-index B-tree nodes every ≈ 4000 ticks). Residual
risk: HDF5 still rewrites some of its own metadata in place (object headers, B-tree
nodes); a kill inside those few writes is covered only as far as these trials reach.

Cost of flushing at 1 kHz, once a second (fake clock, 2 cores): ≈ 2.5 ms per second of
data on average, each tick compressed once. With the default 4096-tick chunks most
flushes take ≈ 1 ms (tail only) and the one that completes a chunk ≈ 7–9 ms; with
``chunk_ticks=1024`` every flush takes ≈ 2.5 ms (p99 ≈ 3 ms). Each open–close is ≈ 0.2 ms.
``append_tick`` costs ≈ 0.8 µs with ``row`` and ≈ 1.2 µs with a list (spills included),
``maybe_flush`` ≈ 0.15 µs when it does not flush.

Because the file is closed between flushes, a reader (a live plot) may open it meanwhile;
the writer opens it with ``locking=False`` so such a reader never blocks the run (a
reader opening it during a flush may find it half-written and should try again).

The layout (documented in ``docs/recording.md``) is plain HDF5: the compound datasets
``/ticks`` and ``/ticks_tail``, the label table ``/labels``, the column datasets of
``/events`` and ``/guides``, the metadata as root attributes (JSON strings for
non-scalars) and the run summary as the JSON root attribute ``summary``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import multiprocessing
import os
import pickle
import platform
import select
import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from multiprocessing import shared_memory
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from dualtip.supervisor.tick.realtime import never_preempting, other_cores

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "TICK_COLUMNS",
    "TICK_DTYPE",
    "Recorder",
    "Recording",
    "RecordingExists",
    "RecordingRefused",
    "join_ticks",
    "load",
    "package_versions",
]

FORMAT = "dualtip.recording"
FORMAT_VERSION = 1

TICK_COLUMNS: tuple[str, ...] = (
    "t_s",
    "handle_x_m",
    "handle_y_m",
    "handle_z_m",
    "nanostage_set_x_m",
    "nanostage_set_y_m",
    "nanostage_set_z_m",
    "nanostage_read_x_m",
    "nanostage_read_y_m",
    "nanostage_read_z_m",
    "piezotube_set_x_m",
    "piezotube_set_y_m",
    "piezotube_set_z_m",
    "amplitude_I_m",
    "amplitude_II_m",
    "force_I_N",
    "force_II_N",
    "haptic_x_N",
    "haptic_y_N",
    "haptic_z_N",
    "motorized_read_x_m",
    "motorized_read_y_m",
    "motorized_read_z_m",
)

_N_COLUMNS = len(TICK_COLUMNS)
CODE_COLUMNS: tuple[str, ...] = ("state", "couplings")

# One row of /ticks and /ticks_tail: the 1-based tick number, the float columns, the label
# codes, and the tick number again (a row torn by a crash has two different numbers).
TICK_DTYPE = np.dtype(
    [("tick", "<u8")]
    + [(name, "<f8") for name in TICK_COLUMNS]
    + [(name, "<i4") for name in CODE_COLUMNS]
    + [("tick_end", "<u8")]
)
_VALUES_OFFSET = TICK_DTYPE.fields["t_s"][1]

EVENT_COLUMNS: tuple[str, ...] = ("t_s", "event", "source", "dest")
GUIDE_COLUMNS: tuple[str, ...] = ("tip", "t_s", "fit", "first_point", "point_count")
CONTACT_COLUMNS: tuple[str, ...] = ("t_s", "task", "tip", "index")

# Root attributes the recorder owns; metadata may not use these keys.
_RESERVED_ATTRS = frozenset({"format", "format_version", "columns", "json_keys", "summary"})

_STR = h5py.string_dtype("utf-8")
_MIN_CHUNK_CACHE_BYTES = 1 << 20


class RecordingRefused(ValueError):
    """The recording's path is one the recorder will not write: a symbolic link (``force``
    never follows one), or not a regular file."""


class RecordingExists(Exception):
    """The recording file already exists and overwriting it was not asked for."""

    def __init__(self, path: Path) -> None:
        super().__init__(f"recording {str(path)!r} already exists; pass --force to overwrite it")
        self.path = path


def package_versions() -> dict[str, str]:
    """Versions of Python, HDF5 and the packages a run depends on, for the metadata."""
    versions = {"python": platform.python_version(), "hdf5": h5py.version.hdf5_version}
    for name in ("dualtip", "numpy", "scipy", "h5py", "transitions", "pydantic", "pluggy"):
        try:
            versions[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (Path, set, frozenset)):
        return str(value) if isinstance(value, Path) else sorted(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable: {value!r}")


def _to_json(value: Any) -> str:
    return json.dumps(value, default=_json_default)


def _is_attr_scalar(value: Any) -> bool:
    return isinstance(value, (bool, int, float, str, np.bool_, np.integer, np.floating))


class Recorder:
    """Records one run into the HDF5 file ``path``.

    ``metadata`` (protocol and configuration as loaded, seed, package versions, start
    time, ...) is stored at once, each top-level key as a root attribute (JSON for
    non-scalars). ``clock`` returns seconds; it only paces :meth:`maybe_flush`.
    ``chunk_ticks`` is the HDF5 chunk length along time; ``buffer_ticks`` (default four
    chunks) how many ticks beyond the last whole chunk on disk may wait in memory before
    ``append_tick`` flushes.

    The ticks wait in a preallocated ring: tick ``n`` (0-based) in slot ``n % capacity``,
    the capacity a whole number of chunks, so a chunk is one contiguous slice and a tick's
    row of ``/ticks_tail`` is ``n % chunk_ticks``. A slot is reused only once its tick is in
    a whole chunk on disk.

    With ``background=True`` (a run on the wall clock) a writer *process* does the
    flushing, so h5py never holds the loop's interpreter lock (a writer thread did, 0.3–4 ms
    a call: longer than a 1 kHz period). The ring lives in shared memory; the loop's work
    per tick stays the copy into it. :meth:`idle` (between ticks, in the time left before
    the next deadline: ``Loop.idlers``), :meth:`maybe_flush` and a full buffer send the
    process the new labels, events, guides, keyframes and contacts, pickled row by row into
    pieces (``_REQUEST``), then how many ticks to write, without waiting: while the pipe has
    no room, or ``idle`` no time, the rest is put off to a later call. The process writes
    exactly as :meth:`flush` does and answers how far the file reaches; the loop waits on it
    only when the ring (twice ``chunk_ticks + buffer_ticks``) is full, counted in
    :attr:`waits`. A write error in the process (``OSError``) is raised on the loop's next
    :meth:`idle`, :meth:`maybe_flush` or send; the file stays as after its last complete
    flush. Without it (the default) every flush runs on the caller's thread.

    Fast path per tick: fill :attr:`row` in place, then ``append_tick(recorder.row, s, c)``
    with codes from :meth:`code` taken once per state, not per tick.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        metadata: Mapping[str, Any],
        force: bool = False,
        flush_interval_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        chunk_ticks: int = 4096,
        buffer_ticks: int | None = None,
        background: bool = False,
    ) -> None:
        if flush_interval_s <= 0 or not math.isfinite(flush_interval_s):
            raise ValueError(f"flush_interval_s must be a positive time, got {flush_interval_s}")
        if chunk_ticks < 1:
            raise ValueError(f"chunk_ticks must be at least 1, got {chunk_ticks}")
        waiting = 4 * chunk_ticks if buffer_ticks is None else buffer_ticks
        if waiting < 1:
            raise ValueError(f"buffer_ticks must be at least 1, got {waiting}")
        clashes = _RESERVED_ATTRS.intersection(metadata)
        if clashes:
            raise ValueError(f"metadata keys {sorted(clashes)} are reserved by the recorder")
        self._clock = clock
        self._flush_interval_s = float(flush_interval_s)
        self._spill = chunk_ticks + waiting
        """Ticks beyond the last whole chunk on disk at which ``append_tick`` flushes."""
        held = 2 * self._spill if background else self._spill
        capacity = chunk_ticks * -(-held // chunk_ticks)
        self._shared: shared_memory.SharedMemory | None = None
        self._writer: _WriterProcess | None = None
        if background:
            self._shared = shared_memory.SharedMemory(create=True,
                                                      size=capacity * TICK_DTYPE.itemsize)
        created = False
        try:
            buffer = (np.zeros(capacity, dtype=TICK_DTYPE) if self._shared is None else
                      np.ndarray(capacity, dtype=TICK_DTYPE, buffer=self._shared.buf))
            self._init_writing(Path(path), chunk_ticks, buffer,
                               max(_MIN_CHUNK_CACHE_BYTES, 2 * chunk_ticks * TICK_DTYPE.itemsize))
            self._appended = 0  # ticks appended (the loop's count)
            self._labels_sent = 0
            self._piece: list[bytes] = []
            """Table rows pickled for the writer process and not yet sent (``_serve``)."""
            self._piece_rows = [0] * len(_TABLES)
            """How many rows of each of ``_tables()`` the piece holds (from their front)."""
            self._piece_bytes = 0
            self._deferred = 0
            self._timer = time.perf_counter
            """s: what ``idle`` budgets its sends by."""
            self.waits = 0
            """Times ``append_tick`` waited for the writer process: its ring was full."""
            self.row = np.zeros(_N_COLUMNS, dtype=np.float64)
            self._create(metadata, force)
            created = True
            self._last_flush = clock()
            if background:
                self._writer = _WriterProcess(self)
        except BaseException:
            self._release()
            if created:  # a recorder that never started leaves no file of no ticks behind
                self.path.unlink(missing_ok=True)
            raise

    def _init_writing(self, path: Path, chunk_ticks: int, buffer: np.ndarray,
                      cache_bytes: int) -> None:
        """What writing the file needs, on both sides: this recorder's, and the writer
        process's (``_writing``) over the same ring ``buffer``."""
        self.path = path
        self._chunk = chunk_ticks
        self._capacity = len(buffer)
        self._buffer = buffer
        raw = buffer.view(np.uint8).reshape(len(buffer), TICK_DTYPE.itemsize)
        self._values = raw[:, _VALUES_OFFSET : _VALUES_OFFSET + 8 * _N_COLUMNS].view(np.float64)
        self._states = buffer["state"]
        self._couplings = buffer["couplings"]
        self._in_chunks = 0  # ticks in whole chunks of /ticks (the writer's count)
        self._in_tail = 0  # ticks in the file: whole chunks, then /ticks_tail
        self._labels: list[str] = []
        self._codes: dict[str, int] = {}
        self._labels_on_disk = 0
        self._events: list[tuple[float, str, str, str]] = []
        self._guides: list[tuple[str, float, str, np.ndarray, np.ndarray]] = []
        self._keyframes: list[tuple[float, Any]] = []
        self._contacts: list[tuple[float, int, str, int, tuple[float, float, float]]] = []
        self._points_on_disk = 0
        self._cache_bytes = cache_bytes
        self._closed = False
        self._lock = threading.Lock()

    @classmethod
    def _writing(cls, path: Path, chunk_ticks: int, buffer: np.ndarray,
                 cache_bytes: int) -> Recorder:
        """The writer process's recorder: it writes ``buffer``'s ticks and the tables it is
        sent, as the loop's own would (``_write_upto``, ``_finish``); it appends nothing."""
        recorder = cls.__new__(cls)
        recorder._init_writing(path, chunk_ticks, buffer, cache_bytes)
        return recorder

    def __repr__(self) -> str:
        return f"Recorder({str(self.path)!r}, ticks={self.ticks}, flushed={self.flushed_ticks})"

    @property
    def ticks(self) -> int:
        """Ticks appended so far (flushed or still buffered)."""
        return self._appended

    @property
    def flushed_ticks(self) -> int:
        """Ticks already in the file: what survives if the process dies now."""
        return self._in_tail

    def code(self, label: str) -> int:
        """The small integer standing for ``label`` (a state name, a couplings string)."""
        code = self._codes.get(label)
        if code is None:
            code = len(self._labels)
            self._labels.append(label)
            self._codes[label] = code
        return code

    def append_tick(self, values: Sequence[float], state: int, couplings: int) -> None:
        """Buffer one tick: ``values`` in :data:`TICK_COLUMNS` order, SI units; codes from
        :meth:`code`. Flushes (or wakes the writer) only when ``buffer_ticks`` ticks wait."""
        if len(values) != _N_COLUMNS:
            raise ValueError(f"a tick has {_N_COLUMNS} values, got {len(values)}")
        n = self._appended
        waiting = n - self._in_chunks
        if waiting >= self._spill:
            writer = self._writer
            if writer is None:
                self.flush()
            else:
                if writer.pending == 0:
                    self._serve(math.inf)
                else:
                    writer.collect(self)
                if n - self._in_chunks >= self._capacity:
                    self.waits += 1
                    self._wait_for_room()
        i = n % self._capacity
        self._values[i] = values
        self._states[i] = state
        self._couplings[i] = couplings
        self._appended = n + 1

    def event(self, t_s: float, event: str, source: str, dest: str) -> None:
        """Record a state-machine transition: ``event`` took ``source`` to ``dest``."""
        self._events.append((float(t_s), str(event), str(source), str(dest)))

    def guide(
        self,
        tip: str,
        t_s: float,
        points: Any,
        amplitudes: Any,
        fit: Mapping[str, Any] | None,
    ) -> None:
        """Record one alignment's guide: contact points (k, 3) m, their amplitudes (k,) m,
        and the sphere fit (``centre_m``, ``radius_m``, ``y0_m``, ``estimator``, ...) or
        ``None`` when the fit was refused."""
        pts = np.array(points, dtype=np.float64).reshape(-1, 3)
        amps = np.array(amplitudes, dtype=np.float64).reshape(-1)
        if len(amps) != len(pts):
            raise ValueError(f"{len(pts)} contact points but {len(amps)} amplitudes")
        self._guides.append((str(tip), float(t_s), _to_json(fit), pts, amps))

    def keyframe(self, t_s: float, belief: Any) -> None:
        """Record the supervisor's belief at ``t_s`` (``dualtip.supervisor.records.belief``:
        plain data, JSON-encoded at the next flush, not now)."""
        self._keyframes.append((float(t_s), belief))

    def contact(self, t_s: float, task: int, tip: str, index: int, point: Sequence[float]) -> None:
        """Record a contact point (x, y, z; m, the tip's frame) kept at ``t_s`` by ``tip``'s
        collector of task ``task``, the ``index``-th it holds (0: a new exploration)."""
        self._contacts.append((float(t_s), int(task), str(tip), int(index),
                               (float(point[0]), float(point[1]), float(point[2]))))

    @property
    def background(self) -> bool:
        """Whether a writer process writes the file (then ``idle`` sends it its work)."""
        return self._writer is not None

    def maybe_flush(self) -> None:
        """Flush (or send the writer everything at once, if its pipe has room) if
        ``flush_interval_s`` of the clock has passed since the last flush."""
        now = self._clock()
        if now - self._last_flush < self._flush_interval_s:
            return
        if self._writer is None:
            self.flush()
            return
        self._writer.collect(self)
        if self._serve(math.inf):
            self._last_flush = now

    def idle(self, spare: float = math.inf, margin: float | None = None) -> None:
        """Between ticks, ``spare`` s before the next deadline: with the writer process, take
        its answers if any came (nothing else that idle), else once ``flush_interval_s``
        has passed send it the table rows since the last message, pickled one by one, in
        pieces of about ``PIECE_BYTES`` (one sent an idle), then what to write (the ticks
        appended so far) — each step begun only within ``spare − margin`` s of now, and
        ``IDLE_SLICE`` at most (no time: put off, up to ``MAX_DEFER`` idles in a row; then
        one step is taken whatever time is left, which may overrun that period). What is
        not sent waits for the next idle; ``flush`` and ``close`` send it all. Without the
        process it does nothing (``maybe_flush`` flushes on the loop's thread).
        ``margin``: ``idle_margin(period)`` of the caller's loop (``RunRecorder``); None:
        ``IDLE_MARGIN``."""
        writer = self._writer
        if writer is None:
            return
        answered = writer.pending and writer.answered()
        if not (answered or self._piece
                or self._clock() - self._last_flush >= self._flush_interval_s):
            return
        forced = self._deferred >= MAX_DEFER
        if margin is None:
            margin = IDLE_MARGIN
        if spare <= margin and not forced:
            self._deferred += 1
            return
        self._deferred = 0
        if answered:
            self._answers()
            return  # one step an idle: the rest at the next
        if self._serve(self._timer() + min(spare - margin, IDLE_SLICE), least=forced):
            self._last_flush = self._clock()

    def flush(self) -> None:
        """Write every tick appended so far, and the tables, to the file, closing it after
        each step (see module docstring for the order and why). Without the writer process
        safe from any thread; with it, from the loop's, and waits until it has written them."""
        if self._closed:
            raise RuntimeError(f"{self!r} is closed")
        self._last_flush = self._clock()
        if self._writer is not None:
            self._send_all()
            return
        with self._lock:
            self._write_upto(self._appended)

    def close(self, summary: Mapping[str, Any]) -> None:
        """Flush, move the last ticks into ``/ticks``, store the run summary (JSON root
        attribute ``summary``), stop the writer process and finish."""
        writer = self._writer
        if writer is not None:
            try:
                self._send_all(summary)
            finally:
                writer.stop()
                self._release()
            self._closed = True
            return
        self.flush()
        with self._lock:
            self._finish(summary)
        self._closed = True

    def abandon(self) -> None:
        """Stop the writer process without writing more (a recording stopped by a write
        error, or closed already)."""
        if self._writer is not None:
            self._writer.stop()
            self._release()

    def _finish(self, summary: Mapping[str, Any]) -> None:
        """After the last flush: the last ticks into ``/ticks``, the summary."""
        if self._in_tail > self._in_chunks:
            self._write_chunk(self._in_chunks, self._in_tail)
        with self._open() as f:
            f.attrs["summary"] = _to_json(summary)

    def _send_all(self, summary: Mapping[str, Any] | None = None) -> None:
        """Send the writer process everything not yet sent and what to write (with
        ``summary``, the end), and wait until it has written it (``flush``, ``close``)."""
        self._writer.collect(self)
        self._serve(math.inf, wait=True, summary=summary)
        self._writer.drain(self)

    def _tables(self) -> tuple[list, ...]:
        """The rows still to send, in ``_TABLES`` order (the labels from ``_labels_sent``)."""
        return (self._labels, self._events, self._guides, self._keyframes, self._contacts)

    def _answers(self) -> None:
        """Take the writer process's answers that arrived; raise its error."""
        self._writer.collect(self)

    def _serve(self, until: float, wait: bool = False,
               summary: Mapping[str, Any] | None = None, least: bool = True) -> bool:
        """Send the writer process the table rows since the last message, pickled one by one
        into pieces while the timer is before ``until`` (one send a call unless ``until`` is
        infinite), then, once every row is sent, what to write now (ticks up to the last
        appended; with ``summary``, the end); ``least``: at least one step (a row pickled,
        the piece sent) whatever the timer says. Without ``wait`` only while its pipe has
        room. Returns whether the write was asked for; raises the process's error (its
        answers are taken by the caller)."""
        writer = self._writer
        writer.raise_error()
        while True:
            # nothing unanswered: the pipe is empty, and a piece fits its buffer
            if not wait and writer.pending and not writer.room():
                return False
            complete = self._fill(until, least)
            if complete and summary is not None:
                self._piece.append(pickle.dumps((_SUMMARY, dict(summary)), _PROTOCOL))
            if complete or self._piece_bytes >= PIECE_BYTES:
                if not least and self._timer() >= until:
                    return False  # sent at the next call
                writer.collect(self)  # unread answers would fill the pipe back: a deadlock
                self._send_piece(self._appended if complete else -1)
                if complete:
                    return True
                if until < math.inf:
                    return False  # one send a call between ticks
            least = False
            if self._timer() >= until:
                return False

    def _fill(self, until: float, least: bool) -> bool:
        """Pickle the next rows into the piece until every row is in (returns True), the
        piece reaches ``PIECE_BYTES`` or the timer ``until`` (with ``least``, after one row
        at least)."""
        piece, counts, timer = self._piece, self._piece_rows, self._timer
        for table, rows in enumerate(self._tables()):
            i = counts[table] + (self._labels_sent if table == 0 else 0)
            while i < len(rows):
                if not least and (self._piece_bytes >= PIECE_BYTES or timer() >= until):
                    return False
                least = False
                row = pickle.dumps((table, rows[i]), _PROTOCOL)
                piece.append(row)
                self._piece_bytes += len(row)
                counts[table] += 1
                i += 1
        return True

    def _send_piece(self, upto: int) -> None:
        """Send the piece (``upto`` ≥ 0: then write the ticks before it) and forget its rows."""
        self._writer.send_bytes(_REQUEST.pack(upto) + b"".join(self._piece))
        counts = self._piece_rows
        self._labels_sent += counts[0]
        for rows, count in zip(self._tables()[1:], counts[1:], strict=True):
            del rows[:count]
        self._piece.clear()
        self._piece_rows = [0] * len(_TABLES)
        self._piece_bytes = 0

    def _wait_for_room(self) -> None:
        """Block until the writer process has freed a slot of the ring (or has failed):
        one message asking for every tick appended frees all but the last chunk's."""
        writer = self._writer
        while self._appended - self._in_chunks >= self._capacity:
            if writer.pending == 0:
                self._serve(math.inf, wait=True)
            writer.collect(self, block=True)

    def _release(self) -> None:
        """Give back the ring's shared memory (the writer process is done with it)."""
        shared, self._shared = self._shared, None
        if shared is not None:  # no view of it may outlive it
            self._buffer = self._values = self._states = self._couplings = None
            shared.close()
            shared.unlink()

    def _write_upto(self, upto: int) -> None:
        """Ticks ``< upto`` to the file: tables, whole chunks, then the tail (the lock held)."""
        self._write_tables()
        chunk = self._chunk
        while self._in_chunks + chunk <= upto:
            self._write_chunk(self._in_chunks, self._in_chunks + chunk)
        start = max(self._in_tail, self._in_chunks)
        if upto > start:
            rows = self._rows(start, upto)
            with self._open() as f:
                f["ticks_tail"][start % chunk : (upto - 1) % chunk + 1] = rows
        self._in_tail = max(self._in_tail, upto)

    def _rows(self, start: int, stop: int) -> np.ndarray:
        """The ring's rows of ticks ``start ≤ n < stop`` (contiguous: within one chunk, or
        whole chunks), numbered 1-based."""
        first = start % self._capacity
        rows = self._buffer[first : first + (stop - start)]
        numbers = np.arange(start + 1, stop + 1, dtype="<u8")
        rows["tick"] = numbers
        rows["tick_end"] = numbers
        return rows

    def _write_chunk(self, start: int, stop: int) -> None:
        """Append ticks ``start ≤ n < stop`` to ``/ticks``: one whole chunk (or, at close,
        the last rows)."""
        rows = self._rows(start, stop)
        with self._open() as f:
            _append(f["ticks"], rows)
        self._in_chunks = stop
        self._in_tail = max(self._in_tail, stop)

    def _create(self, metadata: Mapping[str, Any], force: bool) -> None:
        if self.path.is_symlink():
            raise RecordingRefused(f"recording {str(self.path)!r} is a symbolic link: refusing "
                                   "to write through it")
        if self.path.exists() and not force:
            raise RecordingExists(self.path)
        if self.path.exists() and not self.path.is_file():
            raise RecordingRefused(f"recording {str(self.path)!r} is not a regular file")
        if force:
            self.path.unlink(missing_ok=True)  # a fresh file, never the old one's inode
        try:
            f = h5py.File(self.path, "x", locking=False)
        except FileExistsError as exc:
            raise RecordingExists(self.path) from exc
        try:
            with f:
                self._lay_out(f, metadata)
        except BaseException:  # the file is the one just made (``"x"``): none half-written
            self.path.unlink(missing_ok=True)
            raise

    def _lay_out(self, f: h5py.File, metadata: Mapping[str, Any]) -> None:
        """The new file's attributes (``metadata`` among them) and its empty datasets."""
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["columns"] = list(TICK_COLUMNS)
        json_keys = []
        for key, value in metadata.items():
            if _is_attr_scalar(value):
                f.attrs[key] = value
            else:
                f.attrs[key] = _to_json(value)
                json_keys.append(key)
        f.attrs["json_keys"] = np.array(json_keys, dtype=_STR)
        f.create_dataset(
            "ticks",
            shape=(0,),
            maxshape=(None,),
            dtype=TICK_DTYPE,
            chunks=(self._chunk,),
            compression="lzf",
            shuffle=True,
        )
        f.create_dataset("ticks_tail", shape=(self._chunk,), dtype=TICK_DTYPE)
        _growing(f, "labels", _STR)
        events = f.create_group("events")
        _growing(events, "t_s", "<f8")
        for name in EVENT_COLUMNS[1:]:
            _growing(events, name, _STR)
        guides = f.create_group("guides")
        for name, dtype in zip(GUIDE_COLUMNS, (_STR, "<f8", _STR, "<i8", "<i8"), strict=True):
            _growing(guides, name, dtype)
        _growing(guides, "points_m", "<f8", width=3)
        _growing(guides, "amplitudes_m", "<f8")
        keyframes = f.create_group("keyframes")
        _growing(keyframes, "t_s", "<f8")
        _growing(keyframes, "belief", _STR)
        contacts = f.create_group("contacts")
        for name, dtype in zip(CONTACT_COLUMNS, ("<f8", "<i8", _STR, "<i8"), strict=True):
            _growing(contacts, name, dtype)
        _growing(contacts, "point_m", "<f8", width=3)

    def _open(self) -> h5py.File:
        return h5py.File(self.path, "r+", locking=False, rdcc_nbytes=self._cache_bytes)

    def _write_tables(self) -> None:
        """Labels, events and guides: first, so no tick on disk names a missing label. Takes
        what was appended before it began (the loop may append meanwhile)."""
        new_labels = self._labels[self._labels_on_disk :]
        events, guides = self._events[:], self._guides[:]
        keyframes, contacts = self._keyframes[:], self._contacts[:]
        if not (new_labels or events or guides or keyframes or contacts):
            return
        with self._open() as f:
            _append(f["labels"], new_labels)
            if events:
                columns = list(zip(*events, strict=True))
                for name, column in zip(EVENT_COLUMNS, columns, strict=True):
                    _append(f["events"][name], column)
            group = f["guides"]
            for tip, t_s, fit_json, points, amplitudes in guides:
                row = (tip, t_s, fit_json, self._points_on_disk, len(points))
                for name, value in zip(GUIDE_COLUMNS, row, strict=True):
                    _append(group[name], [value])
                _append(group["points_m"], points)
                _append(group["amplitudes_m"], amplitudes)
                self._points_on_disk += len(points)
            if keyframes:
                _append(f["keyframes/t_s"], [t for t, _ in keyframes])
                _append(f["keyframes/belief"], [_to_json(b) for _, b in keyframes])
            if contacts:
                columns = list(zip(*contacts, strict=True))
                for name, column in zip(CONTACT_COLUMNS, columns[:4], strict=True):
                    _append(f["contacts"][name], column)
                _append(f["contacts/point_m"], np.array(columns[4], dtype=np.float64))
        self._labels_on_disk += len(new_labels)
        del self._events[: len(events)]
        del self._guides[: len(guides)]
        del self._keyframes[: len(keyframes)]
        del self._contacts[: len(contacts)]

class _WriterProcess:
    """The recorder's writer process (spawned: the loop's process may hold threads) and the
    loop's end of its pipe: each message sent is answered once written, in order."""

    def __init__(self, recorder: Recorder) -> None:
        context = multiprocessing.get_context("spawn")
        here, there = context.Pipe()
        spec = (str(recorder.path), recorder._chunk, recorder._capacity,
                recorder._shared.name, recorder._cache_bytes)
        self._process = context.Process(target=_serve_writes, args=(there, spec, other_cores()),
                                        name="dualtip-recorder", daemon=True)
        self._process.start()
        there.close()
        self._conn = here
        self._poller = select.poll()
        self._poller.register(here.fileno(), select.POLLOUT)
        self._answers = select.poll()  # ≈ 1 µs a look; ``Connection.poll`` 20–55 µs
        self._answers.register(here.fileno(), select.POLLIN)
        self.pending = 0
        """Messages sent and not yet answered."""
        self.error: Exception | None = None
        self._started()

    def _started(self) -> None:
        """Wait for the process's first answer (its imports done, the file opened once):
        before the loop starts, so that its start-up (≈ 0.5 s of CPU) does not compete with
        the run's first second (measured: 138 of 320 overruns in ``bench loop``'s first
        phase when it did). A process that did not start fails the first write."""
        try:
            if not self._conn.poll(HANG_S):
                raise OSError("no answer")
            answer = self._conn.recv_bytes()
        except (EOFError, OSError) as exc:
            self.error = OSError(f"the recorder's writer process did not start: {exc!r}")
            return
        if len(answer) > _ANSWER.size:
            self.error = pickle.loads(answer[_ANSWER.size :])

    def room(self) -> bool:
        """Whether the pipe takes a message now."""
        return bool(self._poller.poll(0))

    def answered(self) -> bool:
        """Whether an answer waits to be taken (≈ 1 µs)."""
        return bool(self._answers.poll(0))

    def send_bytes(self, message: bytes) -> None:
        self._conn.send_bytes(message)
        self.pending += 1

    def collect(self, recorder: Recorder, block: bool = False) -> None:
        """Take the answers that arrived (with ``block``, at least one while any is due);
        raise the process's error."""
        self.raise_error()
        conn = self._conn
        while self.pending and (block or self._answers.poll(0)):
            try:
                answer = conn.recv_bytes()
            except (EOFError, OSError) as exc:
                self.error = OSError(f"the recorder's writer process ended: {exc!r}")
                break
            self.pending -= 1
            block = False
            recorder._in_chunks, recorder._in_tail = _ANSWER.unpack_from(answer)
            if len(answer) > _ANSWER.size:
                self.error = pickle.loads(answer[_ANSWER.size :])
        self.raise_error()

    def drain(self, recorder: Recorder) -> None:
        """Block until every message sent is answered."""
        while self.pending:
            self.collect(recorder, block=True)

    def raise_error(self) -> None:
        """Raise, on the caller's thread, the write error that stopped the writer."""
        if self.error is not None:
            raise self.error

    def stop(self) -> None:
        """Close the pipe and let the process end (it ends on the pipe's end of file)."""
        if self._conn.closed:
            return
        self._conn.close()
        self._process.join(HANG_S)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()


_REQUEST = struct.Struct("<q")
"""A message's head: how many ticks the writer process is to have in the file once it has
taken the message's table rows (−1: none yet, more rows follow); pickled ``(table, row)``
pairs follow (``_TABLES`` indices, ``_SUMMARY`` for the run summary)."""
_TABLES = ("labels", "events", "guides", "keyframes", "contacts")
_SUMMARY = len(_TABLES)
_PROTOCOL = pickle.HIGHEST_PROTOCOL
IDLE_MARGIN = 300e-6
"""s of the time left before the next deadline that ``Recorder.idle`` leaves unused: the
simulator's step, the clock's wake-up, and the step begun last (taking the answers, a row's
pickling, a piece's send: 25–60 µs typically, up to ≈ 250 µs of CPU once a second's cold
caches on this machine class), which may overrun the budget."""
IDLE_SLICE = 60e-6
"""s of an idle's time that ``Recorder.idle`` begins steps in at most: a flush spread over
a few periods, each a little longer, rather than one much longer."""
IDLE_SHARE = 0.4
"""Largest fraction of the period ``idle_margin`` leaves unused (at 4 kHz: 100 µs)."""
MAX_DEFER = 1000
"""Idles in a row that may put the sends off for want of time (then one step is taken): a
second at 1 kHz, 0.25 s at 4 kHz; the ring holds ≈ 10 s at 1 kHz, 2.5 s at 4 kHz."""
PIECE_BYTES = 32 * 1024
"""Bytes of pickled rows after which a piece is sent (it fits the pipe's buffer)."""
_ANSWER = struct.Struct("<QQ")
"""The writer process's answer: ticks in whole chunks, ticks in the file; a pickled
exception follows if the write failed."""
POLL_S = 0.01
"""s between the writer process's looks for a message. Waiting on the pipe instead, each
message wakes it synchronously, which places the woken process on the waker's core: the
loop's. ``bench loop --record`` at 1 kHz on 2 loaded cores, 5 runs each way: the periods in
which the loop's thread worked for the recorder were followed by an overrun 10 times in 65
waiting on the pipe (4.75 expected from the same periods shifted by 0.1–0.8 s), 3 in 64
polling (1.75): within the noise of such a machine, not clearly better. A flush waits up to
this long to begin."""
HANG_S = 30.0
"""s the writer process is given to end once the pipe is closed."""


def idle_margin(period: float) -> float:
    """s of the time left that ``Recorder.idle`` leaves unused in a loop of ``period`` s:
    ``IDLE_MARGIN``, at most ``IDLE_SHARE`` of the period (a 4 kHz period is shorter than
    ``IDLE_MARGIN``: the sends would otherwise only ever be forced, or fall to the tick
    when the ring fills). A cold step there may overrun its period."""
    return min(IDLE_MARGIN, IDLE_SHARE * period)


def _serve_writes(conn, spec: tuple, cores: set[int] | None) -> None:
    """The writer process: a :class:`Recorder` over the shared ring (``spec``: path, chunk
    ticks, capacity, shared memory's name, chunk cache bytes; ``Recorder._writing``) that
    takes each message's table rows, writes what it asks (``_REQUEST``) and answers
    (``_ANSWER``, then the error if any); after an error it writes nothing more. A batch
    task (``tick.realtime.never_preempting``), it looks for messages every ``POLL_S``
    rather than waiting on the pipe."""
    if cores is not None:  # off a pinned loop's core (``--realtime``)
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, cores)
    never_preempting()
    path, chunk, capacity, name, cache_bytes = spec
    shared = shared_memory.SharedMemory(name=name)  # its size may be rounded up to pages
    ring = np.ndarray(capacity, dtype=TICK_DTYPE, buffer=shared.buf)
    rec = Recorder._writing(Path(path), chunk, ring, cache_bytes)
    del ring
    error: Exception | None = None
    try:
        try:
            with rec._open():  # warm: h5py's first open in a process is slower
                pass
        except Exception as exc:  # OSError: the run recorder degrades
            error = exc
        conn.send_bytes(_ANSWER.pack(0, 0) + (b"" if error is None else _pickled(error)))
        while True:
            try:
                if not conn.poll(0):  # not blocked on the pipe: a message wakes no one
                    time.sleep(POLL_S)
                    continue
                message = conn.recv_bytes()
            except (EOFError, OSError):
                return
            if error is None:
                try:
                    _take(rec, message)
                except Exception as exc:  # OSError: the run recorder degrades
                    error = exc
            answer = _ANSWER.pack(rec._in_chunks, rec._in_tail)
            if error is not None:
                answer += _pickled(error)
            try:
                conn.send_bytes(answer)
            except OSError:
                return
    finally:
        rec._buffer = rec._values = rec._states = rec._couplings = None
        shared.close()


def _take(rec: Recorder, message: bytes) -> None:
    """One message in the writer process: its table rows appended to ``rec``'s, then the
    ticks it asks for written (and the summary, if it carries one)."""
    (upto,) = _REQUEST.unpack_from(message)
    stream = io.BytesIO(message)
    stream.seek(_REQUEST.size)
    tables, summary = rec._tables(), None
    while stream.tell() < len(message):
        table, row = pickle.load(stream)
        if table == _SUMMARY:
            summary = row
        else:
            tables[table].append(row)
    if upto >= 0:
        rec._write_upto(upto)
        if summary is not None:
            rec._finish(summary)


def _pickled(error: Exception) -> bytes:
    """``error`` as the writer process sends it (an ``OSError`` saying what it was, if it
    cannot be pickled)."""
    try:
        return pickle.dumps(error)
    except (pickle.PicklingError, TypeError, AttributeError):
        return pickle.dumps(OSError(f"{type(error).__name__}: {error}"))


def _growing(group: h5py.Group, name: str, dtype: Any, width: int | None = None) -> None:
    shape, maxshape = ((0,), (None,)) if width is None else ((0, width), (None, width))
    chunks = (256,) if width is None else (256, width)
    group.create_dataset(name, shape=shape, maxshape=maxshape, dtype=dtype, chunks=chunks)


def _append(dataset: h5py.Dataset, rows: Sequence[Any] | np.ndarray) -> None:
    if len(rows) == 0:
        return
    start = dataset.shape[0]
    dataset.resize(start + len(rows), axis=0)
    dataset[start:] = rows


@dataclass(frozen=True)
class Recording:
    """A recording read back: ``ticks`` maps each of :data:`TICK_COLUMNS` to a float64
    array, and ``state`` / ``couplings`` to arrays of label strings."""

    ticks: dict[str, np.ndarray]
    events: list[dict[str, Any]]
    guides: list[dict[str, Any]]
    metadata: dict[str, Any]
    summary: dict[str, Any] | None
    labels: tuple[str, ...] = field(default=())

    def __len__(self) -> int:
        return len(self.ticks["t_s"])


def load(path: str | Path) -> Recording:
    """Read a recording written by :class:`Recorder` (finished, or cut short by a crash)."""
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{str(path)!r} is not a dualtip recording")
        labels = tuple(f["labels"].asstr()[:])
        rows = join_ticks(f["ticks"][:], f["ticks_tail"][:])
        events = _load_events(f["events"])
        guides = _load_guides(f["guides"])
        metadata = _load_metadata(f.attrs)
        summary = json.loads(f.attrs["summary"]) if "summary" in f.attrs else None
    ticks = {name: np.asarray(rows[name], dtype=np.float64) for name in TICK_COLUMNS}
    label_array = np.array([*labels, "?"], dtype=str)  # "?": a code whose label was lost
    for name in CODE_COLUMNS:
        codes = rows[name]
        ticks[name] = label_array[np.where((codes >= 0) & (codes < len(labels)), codes, -1)]
    return Recording(ticks, events, guides, metadata, summary, labels)


def join_ticks(chunks: np.ndarray, tail: np.ndarray) -> np.ndarray:
    """The recorded ticks in order: the rows of ``/ticks`` while their tick numbers run
    1, 2, 3, ..., then the rows of ``/ticks_tail`` that continue the count."""
    expected = np.arange(1, len(chunks) + 1, dtype="<u8")
    good = (chunks["tick"] == expected) & (chunks["tick_end"] == expected)
    n = len(chunks) if good.all() else int(np.argmin(good))
    intact = tail[(tail["tick"] == tail["tick_end"]) & (tail["tick"] > n)]
    numbers, first = np.unique(intact["tick"], return_index=True)
    following = numbers == np.arange(n + 1, n + 1 + len(numbers), dtype="<u8")
    count = len(numbers) if following.all() else int(np.argmin(following))
    return np.concatenate([chunks[:n], intact[first[:count]]])


def _load_events(group: h5py.Group) -> list[dict[str, Any]]:
    columns = {"t_s": group["t_s"][:].tolist()}
    for name in EVENT_COLUMNS[1:]:
        columns[name] = group[name].asstr()[:].tolist()
    count = min(len(column) for column in columns.values())
    return [{name: columns[name][i] for name in EVENT_COLUMNS} for i in range(count)]


def _load_guides(group: h5py.Group) -> list[dict[str, Any]]:
    tips = group["tip"].asstr()[:]
    fits = group["fit"].asstr()[:]
    times, first, counts = group["t_s"][:], group["first_point"][:], group["point_count"][:]
    points, amplitudes = group["points_m"][:], group["amplitudes_m"][:]
    guides = []
    for i in range(min(len(tips), len(fits), len(times), len(first), len(counts))):
        span = slice(int(first[i]), int(first[i] + counts[i]))
        guides.append(
            {
                "tip": str(tips[i]),
                "t_s": float(times[i]),
                "points": points[span],
                "amplitudes": amplitudes[span],
                "fit": json.loads(fits[i]),
            }
        )
    return guides


def _load_metadata(attrs: h5py.AttributeManager) -> dict[str, Any]:
    json_keys = set(attrs.get("json_keys", ()))
    metadata = {}
    for key, value in attrs.items():
        if key in _RESERVED_ATTRS:
            continue
        if key in json_keys:
            metadata[key] = json.loads(value)
        elif isinstance(value, np.generic):
            metadata[key] = value.item()
        else:
            metadata[key] = value
    return metadata
