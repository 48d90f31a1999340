"""What the loop's thread does for the recorder's writer process: between ticks, only in the
time left (``Recorder.idle``), in bounded pieces, everything sent by ``close``; and what a
failing start or a failing run must still give back.

The flush interval runs on a clock the test moves, and the send budget on a timer that
advances a fixed step each time it is read: what is sent is decided by the test, not by
the machine's speed.
"""

from __future__ import annotations

from multiprocessing import shared_memory

import numpy as np
import pytest
from dualtip.supervisor.records import hdf5
from dualtip.supervisor.records.hdf5 import IDLE_MARGIN, MAX_DEFER, Recorder, load
from test_recording import FakeClock
from test_recording_writer import datasets, stopped, values

STEP = 1e-6
"""s the fake timer advances each time it is read."""


class StepTimer:
    """A timer advancing ``STEP`` s a reading."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        self.now += STEP
        return self.now


def background(path, clock: FakeClock) -> Recorder:
    rec = Recorder(path, metadata={}, clock=clock, chunk_ticks=16, background=True)
    rec._timer = StepTimer()
    return rec


def events(rec: Recorder, n: int) -> None:
    state = rec.code("s")
    for i in range(n):
        rec.append_tick(values(i), state, state)
        rec.event(i * 1e-3, f"e{i}", "a", "b")
        rec.keyframe(i * 1e-3, {"task": i, "sphere": [1.0, 2.0 + i]})


def pickled_rows(rec: Recorder) -> int:
    return sum(rec._piece_rows)


def test_idle_sends_nothing_without_time_left_and_close_sends_everything(tmp_path):
    clock = FakeClock()
    rec = background(tmp_path / "r.h5", clock)
    events(rec, 10)
    clock.now = 5.0  # a flush is due
    for _ in range(MAX_DEFER):
        rec.idle(IDLE_MARGIN)  # no time beyond the margin
    assert (rec._writer.pending, pickled_rows(rec), len(rec._events)) == (0, 0, 10)
    rec.idle(0.0)  # put off too often: one row
    assert (rec._writer.pending, pickled_rows(rec)) == (0, 1)
    rec.close({"ok": True})
    recording = load(tmp_path / "r.h5")
    assert [e["event"] for e in recording.events] == [f"e{i}" for i in range(10)]
    assert len(recording) == 10 and recording.summary == {"ok": True}


def test_idle_pickles_rows_only_while_the_timer_allows_then_asks_for_the_write(tmp_path):
    clock = FakeClock()
    rec = background(tmp_path / "r.h5", clock)
    events(rec, 20)  # 1 label, 20 events, 20 keyframes
    with stopped(rec):  # the write asked for stays pending: no answer can come back
        rec.idle(10.0)
        assert (rec._writer.pending, pickled_rows(rec)) == (0, 0)  # no flush due yet
        clock.now = 1.0
        rec.idle(IDLE_MARGIN + 5 * STEP)
        first = pickled_rows(rec)
        assert 0 < first < 41 and rec._writer.pending == 0
        rec.idle(IDLE_MARGIN + 5 * STEP)  # the piece carries on without a new interval
        assert first < pickled_rows(rec) < 41
        for _ in range(41):
            rec.idle(IDLE_MARGIN + 5 * STEP)
        assert (rec._events, rec._keyframes, rec._writer.pending) == ([], [], 1)
    rec.flush()
    assert rec.flushed_ticks == 20 and len(load(tmp_path / "r.h5").events) == 20
    rec.close({})


def record(path, mode: str) -> None:
    """The writer test's run (``test_recording_writer.record``), flushed by ``mode``:
    ``thread`` on the loop's thread, ``idle`` sent by short idles of a fake timer."""
    clock = FakeClock()
    rec = Recorder(path, metadata={"seed": 7}, clock=clock, chunk_ticks=16, buffer_ticks=400,
                   background=mode == "idle")
    rec._timer = StepTimer()
    for i in range(300):
        label = f"task{i // 50}.explore"
        state, couplings = rec.code(label), rec.code("I:z" if i % 70 < 35 else "II:z")
        rec.append_tick(values(i), state, couplings)
        rec.event(i * 1e-3, "next", "a", label)
        if i % 10 == 0:
            rec.keyframe(i * 1e-3, {"task": i // 50, "sphere": [1.0, 2.0 + i]})
        if i % 60 == 5:
            rec.guide("I", i * 1e-3, np.full((i % 7 + 1, 3), i * 1e-9), np.ones(i % 7 + 1),
                      {"radius_m": 2e-6} if i % 120 else None)
            rec.contact(i * 1e-3, i // 50, "II", i % 3, (1e-6, 2e-6, i * 1e-9))
        clock.now = i / 20
        if mode == "idle":
            rec.idle(IDLE_MARGIN + 4 * STEP)
        else:
            rec.maybe_flush()
    rec.close({"ok": True})


def test_rows_sent_in_bounded_pieces_make_the_file_the_loop_would(tmp_path, monkeypatch):
    monkeypatch.setattr(hdf5, "PIECE_BYTES", 200)  # a message of a few rows
    asked = []
    send = Recorder._send_piece
    monkeypatch.setattr(Recorder, "_send_piece",
                        lambda rec, upto: (asked.append(upto), send(rec, upto))[1])
    record(tmp_path / "idle.h5", "idle")
    assert asked.count(-1) > 10 and sum(upto >= 0 for upto in asked) >= 3  # rows, writes
    record(tmp_path / "thread.h5", "thread")
    written, expected = datasets(tmp_path / "idle.h5"), datasets(tmp_path / "thread.h5")
    assert sorted(written) == sorted(expected)
    assert len(written["ticks"]) == 300 and len(written["events/event"]) == 300
    # /ticks_tail is scratch: after close every tick is in /ticks, and which stale rows the
    # tail keeps depends on when the flushes happened
    del written["ticks_tail"], expected["ticks_tail"]
    for name, value in expected.items():
        if name == "attrs":
            for key in value:
                np.testing.assert_array_equal(written[name][key], value[key], err_msg=key)
        else:
            np.testing.assert_array_equal(written[name], value, err_msg=name)


def test_a_writer_that_does_not_spawn_gives_the_shared_memory_and_the_file_back(
        tmp_path, monkeypatch):
    names = []

    class Unspawnable:
        def __init__(self, recorder: Recorder) -> None:
            names.append(recorder._shared.name)
            raise OSError("spawn failed")

    monkeypatch.setattr(hdf5, "_WriterProcess", Unspawnable)
    with pytest.raises(OSError, match="spawn failed"):
        Recorder(tmp_path / "r.h5", metadata={}, background=True)
    with pytest.raises(FileNotFoundError):
        shared_memory.SharedMemory(name=names[0])
    assert not (tmp_path / "r.h5").exists(), "no recording of nothing is left behind"


def test_the_writers_recorder_is_built_as_the_loops_is(tmp_path):
    """``Recorder._writing`` (the writer process's) has every attribute the loop's recorder
    sets for writing: it writes the loop's tables and ticks to the same file."""
    rec = Recorder(tmp_path / "r.h5", metadata={}, chunk_ticks=4)
    writer = Recorder._writing(rec.path, 4, rec._buffer, rec._cache_bytes)
    state = rec.code("s")
    for i in range(6):
        rec.append_tick(values(i), state, state)
    rec.event(0.0, "go", "a", "b")
    writer._tables()[0].extend(rec._labels)
    writer._tables()[1].extend(rec._events)
    writer._write_upto(rec.ticks)
    writer._finish({"by": "writer"})
    recording = load(rec.path)
    np.testing.assert_array_equal(recording.ticks["t_s"], np.arange(6))
    assert recording.events[0]["event"] == "go" and recording.summary == {"by": "writer"}


def test_at_4khz_the_idle_sends_in_the_time_a_period_leaves(tmp_path):
    """A 250 µs period is shorter than ``IDLE_MARGIN``: with the period's margin the rows
    go between ticks, none from a tick (the ring's overflow path)."""
    from dualtip.supervisor.records.hdf5 import idle_margin

    clock = FakeClock()
    rec = background(tmp_path / "r.h5", clock)
    margin = idle_margin(250e-6)
    assert margin < 250e-6 < IDLE_MARGIN
    served = []
    serve = rec._serve
    rec._serve = lambda until, *a, **k: (served.append(until), serve(until, *a, **k))[1]
    events(rec, 10)
    clock.now = 5.0
    for _ in range(50):
        rec.idle(200e-6, margin)
    assert served and all(until < float("inf") for until in served), "sent from the idle"
    assert sum(rec._piece_rows) == 0 and not rec._events, "every row sent"
    rec.close({"ok": True})
    assert len(load(tmp_path / "r.h5").ticks["t_s"]) == 10


def test_a_flush_of_many_pieces_takes_the_answers_as_it_sends(tmp_path, monkeypatch):
    """Each piece is answered; a flush that never read them filled the answers' pipe, the
    writer stopped reading, and the flush's next send waited for ever."""
    monkeypatch.setattr(hdf5, "PIECE_BYTES", 200)
    rec = Recorder(tmp_path / "r.h5", metadata={}, clock=FakeClock(), chunk_ticks=1024,
                   background=True)
    state = rec.code("s")
    for i in range(3000):  # ≈ 600 pieces: more answers than the pipe holds
        rec.append_tick(values(i), state, state)
        rec.event(i * 1e-3, f"e{i}", "a", "b")
    rec.flush()
    assert rec._writer.pending == 0
    rec.close({"ok": True})
    assert len(load(tmp_path / "r.h5").ticks["t_s"]) == 3000


def test_metadata_that_cannot_be_stored_leaves_no_half_written_file(tmp_path):
    path = tmp_path / "r.h5"
    with pytest.raises(TypeError, match="object is not JSON serialisable"):
        Recorder(path, metadata={"protocol": {"sphere": object()}})
    assert not path.exists()
    Recorder(path, metadata={"protocol": {"sphere": "s1"}}).close({})  # the name is free
    assert load(path).summary == {}
