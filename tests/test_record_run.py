"""`dualtip run --record`: the file layout, no silent overwrite, and crash safety."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import h5py
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.records.hdf5 import TICK_COLUMNS, load

ROOT = Path(__file__).resolve().parent.parent
PROTOCOL = str(ROOT / "protocols" / "pick_place.yaml")


def test_recorded_run_has_the_documented_layout_and_every_tick(tmp_path, capsys):
    path = tmp_path / "run.h5"
    status = main(["run", PROTOCOL, "--json", "--record", str(path), "--max-time", "2"])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert status == 1
    with h5py.File(path, "r") as f:
        assert set(TICK_COLUMNS) <= set(f["ticks"].dtype.names)
        assert {"labels", "events", "guides"} <= set(f)
        assert f["ticks"].shape[0] == summary["ticks"]
        assert json.loads(f.attrs["summary"])["ticks"] == summary["ticks"]
    recording = load(path)
    assert recording.metadata["seed"] == summary["seed"]
    assert recording.metadata["protocol"]["name"] == "pick and place one sphere"
    assert recording.metadata["rig_config"]["couplings"]["k_x"] == 10e6
    assert recording.events[0]["event"] == "start"
    assert recording.ticks["state"][0] == "task1.coarse.place"
    commands = [e for e in recording.events if e["source"] == "operator"]
    assert commands and commands[0]["event"] == "confirm"


def test_an_existing_recording_is_kept_unless_forced(tmp_path, capsys):
    path = tmp_path / "run.h5"
    path.write_bytes(b"precious")
    status = main(["run", PROTOCOL, "--record", str(path), "--max-time", "0.1"])
    assert status == 2
    assert "already exists" in capsys.readouterr().err
    assert path.read_bytes() == b"precious"
    assert main(["run", PROTOCOL, "--record", str(path), "--force", "--max-time", "0.1"]) == 1
    assert len(load(path).ticks["t_s"]) == 100


KEEP_TICKING = """
import sys
from pathlib import Path
from dualtip.supervisor.records.run_recorder import RunRecorder
from dualtip.supervisor.run import RunOptions, prepare

run = prepare(RunOptions(protocol=Path(sys.argv[1])))
recorder = RunRecorder(run, sys.argv[2])
loop, clock = run.loop, run.setup.clock
loop.start()
deadline, announced = 0.0, False
while True:
    loop.tick()
    deadline += loop.dt
    clock.wait_until(deadline)
    if not announced and recorder.recorder.flushed_ticks >= 2000:
        print(recorder.recorder.flushed_ticks, flush=True)
        announced = True
"""


def test_a_run_killed_mid_way_leaves_a_readable_recording(tmp_path):
    path = tmp_path / "killed.h5"
    with subprocess.Popen([sys.executable, "-c", KEEP_TICKING, PROTOCOL, str(path)],
                          cwd=ROOT, stdout=subprocess.PIPE, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}) as child:
        try:
            flushed = int(child.stdout.readline())
        finally:
            child.send_signal(signal.SIGKILL)
            child.wait(timeout=30)
    with h5py.File(path, "r") as f:
        assert "ticks" in f
    ticks = load(path).ticks["t_s"]
    assert len(ticks) >= flushed >= 2000
    assert ticks[1] - ticks[0] == 1e-3


def test_step_records_like_run(tmp_path, capsys, monkeypatch):
    import io

    path = tmp_path / "stepped.h5"
    monkeypatch.setattr("sys.stdin", io.StringIO("next\nquit\n"))
    status = main(["step", PROTOCOL, "--json", "--record", str(path)])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert status == 1 and summary["reason"] == "quit by the operator"
    recording = load(path)
    assert len(recording.ticks["t_s"]) == summary["ticks"] > 0
    assert recording.summary["reason"] == "quit by the operator"
