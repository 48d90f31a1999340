"""The run recorder: round trip, overwrite guard, flush pacing, buffer growth, SIGKILL."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from dualtip.supervisor.records.hdf5 import (
    TICK_COLUMNS,
    TICK_DTYPE,
    Recorder,
    RecordingExists,
    join_ticks,
    load,
    package_versions,
)

REPO = Path(__file__).resolve().parents[1]


class FakeClock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def tick_values(i: int) -> np.ndarray:
    """Distinct, checkable values for tick ``i``: column j holds i + j / 100."""
    return i + np.arange(len(TICK_COLUMNS)) / 100.0


def stored_ticks(path: Path) -> int:
    return len(load(path))


METADATA = {
    "seed": 42,
    "start_time": "2024-05-01T10:00:00+00:00",
    "dry_run": False,
    "alpha_a": 3e6,
    "protocol": {"name": "pyramid", "spheres": [1, 2, 3, 4], "n": 12, "d_m": 3e-7},
    "config": {"sim": {"A0_m": 4e-7, "noise": {"amplitude_m": 2e-9}}},
    "versions": {"numpy": np.__version__, "h5py": h5py.__version__},
}


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


def test_round_trip_keeps_ticks_labels_events_guides_metadata_and_summary(tmp_path, clock):
    path = tmp_path / "run.h5"
    rec = Recorder(path, metadata=METADATA, clock=clock, chunk_ticks=64)
    explore = rec.code("task1.alignI.explore")
    lift = rec.code("task1.pickplace.AB")
    x_amp = rec.code("x_amplitude")
    assert rec.code("task1.alignI.explore") == explore
    for i in range(300):
        state, couplings = (explore, x_amp) if i < 200 else (lift, x_amp)
        rec.append_tick(tick_values(i), state, couplings)
        clock.now = i * 1e-3
        rec.maybe_flush()
    rec.event(0.2, "contact", "task1.alignI.explore", "task1.pickplace.AB")
    points = np.array([[1e-6, 2e-6, 1e-7], [1.1e-6, 2.5e-6, 1.2e-7], [0.9e-6, 1.5e-6, 0.8e-7]])
    fit = {
        "centre_m": np.array([3e-6, 2e-6, -1e-6]),
        "radius_m": 2.5e-6,
        "y0_m": 2e-6,
        "estimator": "lstsq",
    }
    rec.guide("I", 0.15, points, [1e-7, 1.2e-7, 0.8e-7], fit)
    rec.guide("II", 0.25, points[:2], [1e-7, 1.2e-7], None)
    summary = {"outcome": "placed", "tasks": [{"sphere": 1, "outcome": "placed"}]}
    rec.close(summary)

    loaded = load(path)
    assert rec.ticks == len(loaded) == 300
    expected = np.array([tick_values(i) for i in range(300)])
    for j, name in enumerate(TICK_COLUMNS):
        np.testing.assert_array_equal(loaded.ticks[name], expected[:, j], err_msg=name)
    assert (
        list(loaded.ticks["state"][198:202])
        == ["task1.alignI.explore"] * 2 + ["task1.pickplace.AB"] * 2
    )
    assert set(loaded.ticks["couplings"]) == {"x_amplitude"}
    assert loaded.events == [
        {
            "t_s": 0.2,
            "event": "contact",
            "source": "task1.alignI.explore",
            "dest": "task1.pickplace.AB",
        }
    ]
    first, second = loaded.guides
    assert (first["tip"], first["t_s"], second["tip"], second["fit"]) == ("I", 0.15, "II", None)
    np.testing.assert_array_equal(first["points"], points)
    np.testing.assert_array_equal(second["amplitudes"], [1e-7, 1.2e-7])
    assert first["fit"] == {**fit, "centre_m": [3e-6, 2e-6, -1e-6]}
    assert loaded.metadata == METADATA
    assert loaded.summary == summary


def test_layout_is_plain_hdf5_chunked_compressed_and_resizable(tmp_path, clock):
    path = tmp_path / "run.h5"
    rec = Recorder(path, metadata=METADATA, clock=clock, chunk_ticks=128)
    rec.append_tick(tick_values(0), rec.code("coarse"), rec.code(""))
    rec.close({})
    with h5py.File(path, "r") as f:
        ticks = f["ticks"]
        assert (ticks.chunks, ticks.maxshape, ticks.compression) == ((128,), (None,), "lzf")
        assert ticks.dtype.names == ("tick", *TICK_COLUMNS, "state", "couplings", "tick_end")
        assert f["ticks"]["tick"].tolist() == [1]
        assert list(f["labels"].asstr()[:]) == ["coarse", ""]
        assert json.loads(f.attrs["protocol"]) == METADATA["protocol"]
        assert f.attrs["seed"] == 42
        assert json.loads(f.attrs["summary"]) == {}


def test_existing_file_is_refused_without_force(tmp_path, clock):
    path = tmp_path / "run.h5"
    Recorder(path, metadata={"seed": 1}, clock=clock).close({})
    with pytest.raises(RecordingExists, match=r"run\.h5.*--force"):
        Recorder(path, metadata={"seed": 2}, clock=clock)
    assert load(path).metadata == {"seed": 1}


def test_force_overwrites_the_previous_recording(tmp_path, clock):
    path = tmp_path / "run.h5"
    old = Recorder(path, metadata={"seed": 1}, clock=clock)
    old.append_tick(tick_values(0), old.code("old"), old.code("old"))
    old.close({"outcome": "old"})
    Recorder(path, metadata={"seed": 2}, clock=clock, force=True).close({"outcome": "new"})
    loaded = load(path)
    assert (len(loaded), loaded.metadata, loaded.summary) == (0, {"seed": 2}, {"outcome": "new"})


@pytest.mark.parametrize(
    ("elapsed_s", "on_disk"),
    [(0.0, 0), (0.999, 0), (1.0, 10), (5.0, 10)],
    ids=["at-start", "just-before-interval", "at-interval", "long-after"],
)
def test_maybe_flush_writes_once_the_interval_of_the_clock_has_passed(
    tmp_path, clock, elapsed_s, on_disk
):
    path = tmp_path / "run.h5"
    rec = Recorder(path, metadata={}, clock=clock, flush_interval_s=1.0)
    state = rec.code("task1.alignI.explore")
    for i in range(10):
        rec.append_tick(tick_values(i), state, state)
    clock.now = elapsed_s
    rec.maybe_flush()
    assert stored_ticks(path) == rec.flushed_ticks == on_disk
    assert rec.ticks == 10


def test_flush_interval_restarts_at_each_flush(tmp_path, clock):
    path = tmp_path / "run.h5"
    rec = Recorder(path, metadata={}, clock=clock, flush_interval_s=1.0)
    state = rec.code("s")
    on_disk = []
    for step in range(1, 31):
        rec.append_tick(tick_values(step), state, state)
        clock.now = step * 0.25
        rec.maybe_flush()
        on_disk.append(stored_ticks(path))
    assert on_disk == [4 * (step // 4) for step in range(1, 31)]


def test_buffer_spills_across_several_chunks_without_losing_a_tick(tmp_path, clock):
    path = tmp_path / "run.h5"
    rec = Recorder(path, metadata={}, clock=clock, chunk_ticks=16, buffer_ticks=40)
    codes = [rec.code(f"task1.pickplace.{step}") for step in "ABCDEF"]
    n = 16 * 11 + 5
    for i in range(n):
        rec.append_tick(tick_values(i), codes[i % 6], codes[(i + 1) % 6])
    # Each spill writes the whole chunks (3 × 16) and leaves 8 ticks in /ticks_tail.
    assert (rec.ticks, rec.flushed_ticks, stored_ticks(path)) == (n, 152, 152)
    with h5py.File(path, "r") as f:
        assert f["ticks"].shape == (144,)
    rec.close({})
    loaded = load(path)
    np.testing.assert_array_equal(loaded.ticks["t_s"], np.arange(n))
    np.testing.assert_array_equal(loaded.ticks["haptic_z_N"], np.arange(n) + 0.19)
    assert list(loaded.ticks["state"][:7]) == [f"task1.pickplace.{s}" for s in "ABCDEFA"]
    assert loaded.ticks["couplings"][-1] == f"task1.pickplace.{'ABCDEF'[n % 6]}"


def test_row_is_the_in_place_fast_path(tmp_path, clock):
    path = tmp_path / "run.h5"
    rec = Recorder(path, metadata={}, clock=clock)
    state = rec.code("s")
    for i in range(3):
        rec.row[:] = tick_values(i)
        rec.append_tick(rec.row, state, state)
    rec.close({})
    np.testing.assert_array_equal(load(path).ticks["force_II_N"], np.arange(3) + 0.16)


@pytest.mark.parametrize("length", [1, len(TICK_COLUMNS) + 1], ids=["one-value", "one-too-many"])
def test_a_tick_of_the_wrong_length_is_refused(tmp_path, clock, length):
    rec = Recorder(tmp_path / "run.h5", metadata={}, clock=clock)
    with pytest.raises(ValueError, match=f"{len(TICK_COLUMNS)} values"):
        rec.append_tick([0.0] * length, 0, 0)


def test_metadata_may_not_use_the_recorder_attribute_names(tmp_path, clock):
    with pytest.raises(ValueError, match="summary"):
        Recorder(tmp_path / "run.h5", metadata={"summary": "x"}, clock=clock)


def test_guide_needs_one_amplitude_per_point(tmp_path, clock):
    rec = Recorder(tmp_path / "run.h5", metadata={}, clock=clock)
    with pytest.raises(ValueError, match="3 contact points but 2 amplitudes"):
        rec.guide("I", 0.0, np.zeros((3, 3)), [0.0, 0.0], None)


def test_a_live_recording_is_readable_between_flushes(tmp_path, clock):
    path = tmp_path / "run.h5"
    rec = Recorder(path, metadata={"seed": 3}, clock=clock)
    rec.append_tick(tick_values(0), rec.code("s"), rec.code("c"))
    rec.flush()
    loaded = load(path)
    assert (len(loaded), loaded.summary, loaded.metadata) == (1, None, {"seed": 3})


# Appends ticks as fast as it can on a fake clock (1 ms a tick, so a flush every 1000
# ticks), announces on stdout once `threshold` ticks are on disk, and keeps on recording
# until it is killed.
_WRITER = """
import sys
from dualtip.supervisor.records.hdf5 import Recorder

path, threshold = sys.argv[1], int(sys.argv[2])
now = [0.0]
rec = Recorder(path, metadata={"seed": 7}, clock=lambda: now[0], chunk_ticks=256)
state = rec.code("task1.alignI.explore")
couplings = rec.code("x_amplitude")
announced = False
for i in range(100_000_000):
    rec.row[0] = i * 1e-3
    rec.row[1] = float(i)
    rec.append_tick(rec.row, state, couplings)
    now[0] = i * 1e-3
    rec.maybe_flush()
    if not announced and rec.flushed_ticks >= threshold:
        print(rec.flushed_ticks, flush=True)
        announced = True
"""


@pytest.mark.parametrize("threshold", [2_000, 20_000], ids=["early", "later"])
def test_sigkill_mid_run_leaves_a_readable_file_with_every_flushed_tick(tmp_path, threshold):
    path = tmp_path / "killed.h5"
    with subprocess.Popen(
        [sys.executable, "-c", _WRITER, str(path), str(threshold)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    ) as proc:
        try:
            announced = proc.stdout.readline()
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
        assert announced, proc.stderr.read()
    assert proc.returncode == -signal.SIGKILL
    flushed = int(announced)
    with h5py.File(path, "r") as f:
        ticks = join_ticks(f["ticks"][:], f["ticks_tail"][:])
        labels = list(f["labels"].asstr()[:])
    assert len(ticks) >= flushed >= threshold
    np.testing.assert_array_equal(ticks["handle_x_m"], np.arange(len(ticks)))
    assert labels == ["task1.alignI.explore", "x_amplitude"]
    assert set(ticks["state"]) == {0}


def test_package_versions_name_the_libraries_a_recording_depends_on():
    versions = package_versions()
    assert (versions["numpy"], versions["h5py"]) == (np.__version__, h5py.__version__)
    assert versions["hdf5"] == h5py.version.hdf5_version


def numbered_rows(numbers) -> np.ndarray:
    rows = np.zeros(len(numbers), dtype=TICK_DTYPE)
    rows["tick"] = rows["tick_end"] = numbers
    rows["t_s"] = numbers
    return rows


@pytest.mark.parametrize(
    ("chunks", "tail", "expected"),
    [
        (range(1, 9), [9, 10, 3, 4], range(1, 11)),
        (range(1, 9), [5, 6, 7, 8], range(1, 9)),
        ([1, 2, 3, 4, 0, 0, 0, 0], [5, 6, 7, 8, 9], range(1, 10)),
        ([1, 2, 3, 4], [6, 7], range(1, 5)),
        ([], [1, 2, 2, 3], range(1, 4)),
    ],
    ids=["tail-continues", "tail-stale", "chunk-never-written", "gap-in-tail", "duplicate"],
)
def test_join_ticks_keeps_the_unbroken_count(chunks, tail, expected):
    joined = join_ticks(numbered_rows(list(chunks)), numbered_rows(list(tail)))
    assert joined["t_s"].tolist() == list(expected)


def test_join_ticks_drops_a_row_torn_by_a_crash():
    tail = numbered_rows([5, 6, 7])
    tail["tick_end"][1] = 2
    assert join_ticks(numbered_rows([1, 2, 3, 4]), tail)["t_s"].tolist() == [1, 2, 3, 4, 5]
