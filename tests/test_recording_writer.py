"""The recorder's writer process: the loop never waits on HDF5 while its ring has room, a
write error reaches the loop, nothing appended while the process writes is lost, and the
file is the one the loop's own thread would have written, row for row.

A stopped process (``SIGSTOP``) stands in for a slow disk: what the loop does meanwhile is
decided by the test, not by the machine's speed. The deadlines only turn a hang (the
defect) into a failure.
"""

from __future__ import annotations

import contextlib
import os
import signal

import h5py
import numpy as np
import pytest
from dualtip.supervisor.records.hdf5 import TICK_COLUMNS, Recorder, load
from test_recording import FakeClock as Clock


def values(i: int) -> np.ndarray:
    return i + np.arange(len(TICK_COLUMNS)) / 100.0


@contextlib.contextmanager
def stopped(rec: Recorder):
    """The recorder's writer process stopped while the block runs."""
    pid = rec._writer._process.pid
    os.kill(pid, signal.SIGSTOP)
    try:
        yield pid
    finally:
        os.kill(pid, signal.SIGCONT)


def test_the_loop_keeps_appending_while_the_writer_is_stopped(tmp_path):
    clock = Clock()
    rec = Recorder(tmp_path / "r.h5", metadata={}, clock=clock, chunk_ticks=16,
                   buffer_ticks=16, background=True)
    state = rec.code("task1.alignI.explore")
    with stopped(rec):
        # the ring holds twice 16 + 16 ticks: all of these fit while the writer is stopped
        for i in range(64):
            rec.append_tick(values(i), state, state)
            clock.now = i / 8
            rec.maybe_flush()
        assert (rec.ticks, rec.flushed_ticks, rec.waits) == (64, 0, 0)
    rec.close({"ok": True})
    recording = load(tmp_path / "r.h5")
    np.testing.assert_array_equal(recording.ticks["t_s"], np.arange(64))
    assert recording.summary == {"ok": True}


@pytest.mark.parametrize("early_flush", [False, True])
def test_a_full_ring_waits_for_the_writer_and_loses_no_tick(tmp_path, early_flush):
    clock = Clock()
    rec = Recorder(tmp_path / "r.h5", metadata={}, clock=clock, chunk_ticks=8, buffer_ticks=8,
                   background=True)
    state = rec.code("s")
    n = 8 * 4 + 8 * 5 + 3  # beyond the ring of 32: the loop must wait, then go on
    pid = rec._writer._process.pid
    os.kill(pid, signal.SIGSTOP)
    if early_flush:  # a message asking for one tick is still out when the ring fills
        rec.append_tick(values(0), state, state)
        clock.now = 1.0
        rec.maybe_flush()

    wait = rec._wait_for_room

    def go_on_once_waiting():  # the loop is about to wait: the writer goes on
        os.kill(pid, signal.SIGCONT)
        wait()

    rec._wait_for_room = go_on_once_waiting
    try:
        for i in range(rec.ticks, n):
            rec.append_tick(values(i), state, state)
    finally:
        os.kill(pid, signal.SIGCONT)
    assert rec.waits >= 1
    rec.close({})
    np.testing.assert_array_equal(load(tmp_path / "r.h5").ticks["t_s"], np.arange(n))


def test_a_write_error_in_the_writer_reaches_the_loop(tmp_path):
    clock = Clock()
    path = tmp_path / "r.h5"
    rec = Recorder(path, metadata={}, clock=clock, chunk_ticks=16, background=True)
    state = rec.code("s")
    rec.append_tick(values(0), state, state)
    path.unlink()  # the process's next session cannot open the file
    clock.now = 1.0
    rec.maybe_flush()
    with pytest.raises(OSError, match="No such file"):
        rec.close({})
    clock.now = 2.0
    with pytest.raises(OSError, match="No such file"):
        rec.maybe_flush()
    assert not rec._writer._process.is_alive()


def test_events_recorded_while_the_writer_is_stopped_are_kept(tmp_path):
    clock = Clock()
    rec = Recorder(tmp_path / "r.h5", metadata={}, clock=clock, chunk_ticks=16,
                   background=True)
    state = rec.code("s")
    rec.event(0.0, "start", "initial", "task1.coarse.place")
    rec.append_tick(values(0), state, state)
    with stopped(rec):
        clock.now = 1.0
        rec.maybe_flush()  # the first event is on its way
        rec.event(0.5, "confirm", "task1.coarse.place", "task1.alignI.lower")
    rec.close({})
    events = load(tmp_path / "r.h5").events
    assert [e["event"] for e in events] == ["start", "confirm"]


def record(path, background: bool) -> None:
    """A run's worth of everything a recorder takes, flushed at fixed ticks."""
    clock = Clock()
    rec = Recorder(path, metadata={"seed": 7, "protocol": {"tasks": [1, 2]}}, clock=clock,
                   chunk_ticks=16, buffer_ticks=400, background=background)
    for i in range(300):
        label = f"task{i // 50}.explore"
        state, couplings = rec.code(label), rec.code("I:z" if i % 70 < 35 else "II:z")
        rec.append_tick(values(i), state, couplings)
        if i % 50 == 0:
            rec.event(i * 1e-3, "next", "a", label)
            rec.keyframe(i * 1e-3, {"task": i // 50, "sphere": [1.0, 2.0 + i]})
        if i % 60 == 5:
            rec.guide("I", i * 1e-3, np.full((i % 7 + 1, 3), i * 1e-9), np.ones(i % 7 + 1),
                      {"radius_m": 2e-6, "estimator": "drifting"} if i % 120 else None)
            rec.contact(i * 1e-3, i // 50, "II", i % 3, (1e-6, 2e-6, i * 1e-9))
        if i % 23 == 0:
            clock.now = float(i)
            rec.maybe_flush()
    rec.close({"ok": True, "ticks": 300})


def datasets(path) -> dict:
    found = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, item: found.__setitem__(name, item[()])
                     if isinstance(item, h5py.Dataset) else None)
        found["attrs"] = dict(f.attrs)
    return found


def test_the_writer_process_writes_the_file_the_loop_would(tmp_path):
    record(tmp_path / "process.h5", background=True)
    record(tmp_path / "thread.h5", background=False)
    written, expected = datasets(tmp_path / "process.h5"), datasets(tmp_path / "thread.h5")
    assert sorted(written) == sorted(expected)
    assert len(written["ticks"]) == 300 and len(written["guides/tip"]) == 5
    for name, value in expected.items():
        if name == "attrs":
            assert written[name].keys() == value.keys()
            for key in value:
                np.testing.assert_array_equal(written[name][key], value[key], err_msg=key)
        else:
            np.testing.assert_array_equal(written[name], value, err_msg=name)
