"""Computations taken off the tick: a fit submitted on one tick is used ``latency`` s of rig
time later, computed meanwhile where it cannot delay the loop.

A guide fit (``drifting``: ≈ 1.7 ms of CPU, more under load) does not fit in a 250 µs tick.
``Offload.submit(fn, *args, **kwargs)`` returns a ``Job`` at once; the caller counts its own
ticks and, once ``ticks_for(latency)`` of them have passed, asks ``ready(job)`` and takes
``job.result()``. Where the
job is computed depends on the clock the loop runs on (``Loop.run`` says, ``serving``):

- **virtual clock** (simulated rigs, tests, benches' trials): in the loop's own thread,
  between ticks (``idle``) or, at the latest, when it is due (``ready``). The result is
  taken on exactly the tick it is due, so a seeded run is the same run on a fast machine or
  a slow one (the summaries and recordings do not depend on how long a fit took).
- **wall clock** (a rig on hardware, ``bench loop``'s wall-clock part): in a helper process
  started when the loop starts (a thread would hold the interpreter's lock for up to
  ``sys.getswitchinterval()`` at a time, ≈ 5 ms, delaying the tick); under ``--realtime`` an
  ordinary process (a batch task: woken, it does not preempt the loop), off the loop's
  core. The job is sent between ticks (``idle``: the pickling is not on a tick), at most
  ``CHUNK`` bytes an idle (a retract's approach is ≈ 0.24 MB: sent whole through the 64 KiB
  pipe it held the loop 0.2–0.9 ms), only in the time the period has left (``idle(spare)``,
  less ``SEND_MARGIN``; its pickling, one step, only with ``PICKLE_TIME`` of that left: not
  after a phase entry's tick, which alone takes half a 4 kHz period; at most ``MAX_DEFER``
  idles in a row put off) and only while the helper's socket has room; it is ``ready`` on
  the first tick at or after the due one on which it has arrived (the loop never waits for
  it; ``late`` counts the ticks it was awaited past its due one). A function that cannot be
  sent (not importable by name) is computed in the loop's thread between ticks, as on a
  virtual clock; a helper that died is replaced by the same. What is sent copies nothing in
  the loop's process: the arrays go out of band as views of their own memory (`_Wire`),
  each piece its own message.

Either way a job's exception is raised by ``result()``, as a direct call would have raised
it.
"""

from __future__ import annotations

import contextlib
import io
import math
import multiprocessing
import os
import pickle
import select
import struct
import time
from collections import deque
from collections.abc import Callable

import numpy as np
from dualtip.supervisor.tick.realtime import never_preempting, other_cores

__all__ = ["CHUNK", "LATENCY", "MAX_DEFER", "PICKLE_TIME", "SEND_MARGIN", "Job", "Offload",
           "ticks_for"]

LATENCY = 0.02
"""s of rig time from a fit's submission to the tick its result is used on (20 ticks at
1 kHz, 80 at 4 kHz): ≈ 10× a ``drifting`` fit's CPU time, so a helper process on a busy
machine still delivers it in time."""


CHUNK = 32 * 1024
"""Bytes sent to the helper between two ticks at most (half the pipe's buffer, so a write
does not wait for the helper to read)."""
SEND_MARGIN = 100e-6
"""s of the time left before the next deadline that the sends leave unused: the simulator's
step and the clock's wake-up come after them (a 32 KiB part costs 10–50 µs, a job's
pickling 30–170 µs on this machine class)."""
PICKLE_TIME = 100e-6
"""s a job's pickling is begun only with this much left before the sends' end (``SEND_MARGIN``
before the deadline): it is one step that cannot be cut, 45–200 µs on a cold idle of this
machine class, and one begun with 40 µs left after a retract's entry tick (≈ 110 µs of a
250 µs period) overran that period in 2 runs of 3 (``bench loop --rig sim --rate 4000
--realtime``). After an ordinary 4 kHz tick (≈ 20 µs) it fits."""
MAX_DEFER = 8
"""Idles in a row that may put a send off for want of time (then one step is sent: a job
must not wait for a quiet period that never comes)."""

ONE_THREAD = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                     "MKL_NUM_THREADS")}
"""The helper's environment: its native thread pools of one thread (``tick.threads``)."""


def ticks_for(latency: float, dt: float) -> int:
    """Whole ticks of ``dt`` s covering ``latency`` s (at least one)."""
    return max(1, math.ceil(latency / dt - 1e-9))


class Job:
    """One submitted computation: ``done`` once its result (or exception) is in."""

    __slots__ = ("_call", "_error", "_value", "done", "sent")

    def __init__(self, call: tuple[Callable, tuple, dict]):
        self._call = call
        self._value = None
        self._error: BaseException | None = None
        self.done = False
        self.sent = False

    def compute(self) -> None:
        """Run the computation here and now (the loop's thread)."""
        fn, args, kwargs = self._call
        try:
            self._value = fn(*args, **kwargs)
        except Exception as exc:
            self._error = exc
        self._settle()

    def _settle(self) -> None:
        self.done = True
        self._call = None

    def result(self):
        """The computation's value; raises its exception."""
        if self._error is not None:
            raise self._error
        return self._value


class Offload:
    """The run's lane for computations off the tick (module docstring)."""

    __slots__ = ("_conn", "_deferred", "_inflight", "_partial", "_poller", "_process", "_queue",
                 "_wire", "late")

    def __init__(self):
        self._queue: deque[Job] = deque()
        self._inflight: deque[Job] = deque()
        self._partial: list | None = None
        """The job being sent, its pickled call and the bytes of it sent so far."""
        self._process = None
        self._conn = None
        self._poller = None
        """Whether the helper's socket has room (``POLLOUT``), while it runs."""
        self._deferred = 0
        """Consecutive idles that put a send off (``SEND_MARGIN``)."""
        self._wire: _Wire | None = None
        """The helper's pickler, while it runs."""
        self.late = 0
        """Ticks on which a due job's result had not yet arrived from the helper."""

    @property
    def helper(self) -> bool:
        """Whether jobs go to a helper process (the loop runs on the wall clock)."""
        return self._conn is not None

    def submit(self, fn: Callable, *args, **kwargs) -> Job:
        """Queue ``fn(*args, **kwargs)``; the arguments must not change afterwards."""
        job = Job((fn, args, kwargs))
        self._queue.append(job)
        return job

    def ready(self, job: Job) -> bool:
        """On a tick the job is due (or after): whether its outcome can be used now — on a
        virtual clock always (computing it if need be), with a helper once it has arrived
        (else the tick counts as ``late``: also while it still waits to be sent, which an
        idle short of time puts off — computing it here would hold the tick for the whole
        fit, 8–25 ms for the calibration's). Then ``job.result()`` gives it."""
        if not job.done:
            self._collect()
        if not job.done:
            if self.helper:
                self.late += 1
                return False
            self._compute_through(job)
        return True

    def idle(self, spare: float = math.inf) -> None:
        """Between ticks, ``spare`` s before the next deadline: with a helper, send what was
        submitted for at most ``spare − SEND_MARGIN`` s, a job's pickling begun only with
        ``PICKLE_TIME`` of that left (no time for a step: put off, up to ``MAX_DEFER`` idles
        in a row) and collect what arrived; without, compute what was submitted."""
        if not self._queue and not self._inflight and self._partial is None:
            return
        if self.helper:
            now = time.perf_counter()
            until = now + spare - SEND_MARGIN
            forced = self._deferred >= MAX_DEFER
            waiting = self._queue or self._partial is not None
            put_off = not (until > now or forced) or not self._send(until, forced)
            self._deferred = self._deferred + 1 if put_off and waiting else 0
            self._collect()
        else:
            while self._queue:
                self._queue.popleft().compute()

    def serving(self, helper: bool) -> _Serving:
        """``with offload.serving(helper):`` for the loop's run: a helper process while it
        lasts if ``helper`` (the loop is on the wall clock), else computed in the loop's
        thread."""
        return _Serving(self, helper)

    def _compute_through(self, job: Job) -> None:
        """Compute, in order, the queued jobs up to ``job``."""
        while self._queue:
            queued = self._queue.popleft()
            queued.compute()
            if queued is job:
                return

    def _send(self, until: float, forced: bool = False) -> bool:
        """Send the queued jobs to the helper: ``CHUNK`` bytes at most, until the wall clock
        (``time.perf_counter``) passes ``until`` (s), a job's pickling begun only with
        ``PICKLE_TIME`` left before it (``forced``: one step whatever is left), and only
        while the helper's socket takes them without waiting (a helper still importing, or
        not scheduled, reads nothing: a blocking send held the loop until it did). The rest
        goes on in the next idle; a job that cannot be pickled is computed here. False when
        it took no step for want of time (the pickling did not fit): only that puts a send
        off towards ``MAX_DEFER``; a full socket does not (the helper is busy with a fit:
        forcing the next step would not make it read sooner)."""
        conn, budget, clock = self._conn, CHUNK, time.perf_counter
        moved = False
        while budget > 0 and not (moved and clock() > until):
            if self._partial is None:
                if not self._queue:
                    return True
                if clock() + PICKLE_TIME > until and (moved or not forced):
                    return moved
                job = self._queue.popleft()
                try:
                    self._partial = [job, self._wire(job._call), 0, 0]
                except (pickle.PicklingError, AttributeError, TypeError):
                    job.compute()
                moved = True
                continue
            job, segments, index, offset = self._partial
            piece = segments[index][offset:offset + budget]
            if piece:  # an empty array's buffer: nothing to send
                if not self._poller.poll(0):
                    return True
                try:
                    conn.send_bytes(piece)  # a view: the kernel's copy is the only one
                except OSError:
                    self._lost()
                    return True
            moved = True
            budget -= len(piece)
            offset += len(piece)
            if offset == len(segments[index]):
                index, offset = index + 1, 0
            self._partial[2:] = [index, offset]
            if index == len(segments):
                self._partial = None
                job.sent = True
                self._inflight.append(job)
        return True

    def _collect(self) -> None:
        conn = self._conn
        if conn is None:
            return
        try:
            while self._inflight and conn.poll():
                ok, value = pickle.loads(conn.recv_bytes())
                job = self._inflight.popleft()
                if ok:
                    job._value = value
                else:
                    job._error = value
                job._settle()
        except (OSError, EOFError):
            self._lost()

    def _lost(self) -> None:
        """The helper died: what it held is computed here, in order, and so is the rest."""
        self._stop()
        if self._partial is not None:
            self._queue.appendleft(self._partial[0])
            self._partial = None
        for job in reversed(self._inflight):
            job.sent = False
            self._queue.appendleft(job)
        self._inflight.clear()

    def _start(self) -> None:
        context = multiprocessing.get_context("spawn")
        here, there = context.Pipe()
        process = context.Process(target=_serve, args=(there, other_cores()),
                                  name="dualtip-offload", daemon=True)
        with _environment(ONE_THREAD):  # the helper's BLAS: one thread, as the loop's
            process.start()
        there.close()
        self._wire = _Wire()
        self._wire((_array, (np.zeros((2, 3)), "<f8", (2, 3)), {}))  # warm: a first is slow
        self._poller = select.poll()
        self._poller.register(here.fileno(), select.POLLOUT)
        self._process, self._conn = process, here

    def _stop(self) -> None:
        conn, process = self._conn, self._process
        self._conn = self._process = self._poller = self._wire = None
        if conn is not None:
            conn.close()
        if process is not None:  # what it computes is no longer wanted: no need to wait
            process.kill()
            process.join()


class _Serving:
    __slots__ = ("_helper", "_offload")

    def __init__(self, offload: Offload, helper: bool):
        self._offload, self._helper = offload, helper

    def __enter__(self) -> Offload:
        if self._helper:
            self._offload._start()
        return self._offload

    def __exit__(self, *exc) -> None:
        offload = self._offload
        if offload.helper:
            offload._collect()
            offload._lost()  # what is still out is computed here when taken


@contextlib.contextmanager
def _environment(values: dict[str, str]):
    """``os.environ`` updated with ``values`` while the block runs."""
    saved = {name: os.environ.get(name) for name in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class _Pickler(pickle.Pickler):
    """Protocol 5, a contiguous NumPy array of plain numbers as its raw buffer out of band
    (`_array` rebuilds it): NumPy's own reduction pickles an array's first export in
    60–90 µs on this machine class, a ``PickleBuffer`` of it in 2–6 µs."""

    def reducer_override(self, obj):
        if (type(obj) is np.ndarray and not obj.dtype.hasobject
                and obj.dtype.names is None and obj.flags.c_contiguous):
            return _array, (pickle.PickleBuffer(obj), obj.dtype.str, obj.shape)
        return NotImplemented


def _array(buffer, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
    """The array `_Pickler` sent: ``buffer``'s bytes as ``dtype`` of ``shape`` (writable
    where the buffer is)."""
    return np.frombuffer(buffer, dtype=dtype).reshape(shape)


class _Wire:
    """Calls as the segments sent for them: the lengths (``<I`` count, ``<Q`` each), the
    pickle (protocol 5) and the arrays' buffers out of band — views, not copies, so that
    an idle copies nothing (the kernel copies the ``CHUNK`` it sends).

    One pickler serves every call of a run, its memo cleared after each: building one costs
    2–3 µs warm but 37–90 µs on a cold idle. In ``bench loop --rig sim --rate 4000
    --realtime`` the retract's pickling step took 138–154 µs in 3 runs with it, 133–345 µs
    in 5 runs with a pickler built per call."""

    __slots__ = ("_buffers", "_out", "_pickler")

    def __init__(self):
        self._out = io.BytesIO()
        self._buffers: list[pickle.PickleBuffer] = []
        self._pickler = self._fresh()

    def _fresh(self) -> _Pickler:
        return _Pickler(self._out, protocol=5, buffer_callback=self._buffers.append)

    def __call__(self, call) -> list[memoryview]:
        """The segments of ``call``; raises what pickling it raised (the pickler is then
        built anew: one that failed part-way is not reused)."""
        out, buffers, pickler = self._out, self._buffers, self._pickler
        out.seek(0)
        out.truncate()
        try:
            pickler.dump(call)
            segments = [memoryview(out.getvalue())]  # the pickle alone: a few hundred bytes
            segments += [buffer.raw() for buffer in buffers]
        except BaseException:
            self._pickler = self._fresh()
            raise
        finally:
            pickler.clear_memo()  # it holds the call's objects
            buffers.clear()
        lengths = struct.pack(f"<I{len(segments)}Q", len(segments),
                              *[len(segment) for segment in segments])
        return [memoryview(lengths), *segments]


def _expected(first: bytes) -> int:
    """Bytes of the whole call `_Wire` sent, from its first message (its lengths)."""
    (count,) = struct.unpack_from("<I", first)
    return 4 + 8 * count + sum(struct.unpack_from(f"<{count}Q", first, 4))


def _unwire(payload: bytearray):
    """The call `_Wire` sent (its arrays writable, in ``payload``)."""
    (count,) = struct.unpack_from("<I", payload)
    lengths = struct.unpack_from(f"<{count}Q", payload, 4)
    view, start = memoryview(payload), 4 + 8 * count
    segments = []
    for length in lengths:
        segments.append(view[start:start + length])
        start += length
    return pickle.loads(segments[0], buffers=segments[1:])


def _serve(conn, cores: set[int] | None = None) -> None:
    """The helper process: off the loop's core (``cores``) and a batch task (woken by a
    send, it does not preempt the loop: ``never_preempting``), compute each job received
    (in parts, the whole as `_Wire` made it: the first part is its lengths, so the bytes
    that follow are known), send back ``(ok, value)``."""
    never_preempting()
    if cores is not None:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, cores)
    from dualtip.supervisor.tick.threads import import_fits

    import_fits()

    while True:
        try:
            parts = [conn.recv_bytes()]
            expected, received = _expected(parts[0]), len(parts[0])
            while received < expected:
                parts.append(conn.recv_bytes())
                received += len(parts[-1])
        except (EOFError, OSError):
            return
        payload = bytearray().join(parts)
        fn, args, kwargs = _unwire(payload)
        try:
            reply = (True, fn(*args, **kwargs))
        except Exception as exc:
            reply = (False, exc)
        try:
            data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:
            data = pickle.dumps((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
        try:
            conn.send_bytes(data)
        except OSError:
            return
