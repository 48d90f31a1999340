"""Recording degrades, never crashes (issue 16 item 5): a full disk stops the recording with
one warning and a readable file while the run finishes; ``--force`` never follows a symbolic
link nor overwrites an input of the run."""

import errno
import json
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.records import hdf5
from dualtip.supervisor.records.hdf5 import load

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"


def test_a_full_disk_stops_the_recording_once_and_the_run_finishes(tmp_path, capsys,
                                                                   monkeypatch):
    path = tmp_path / "run.h5"
    real_open, opened = hdf5.Recorder._open, []

    def filling(recorder):
        opened.append(1)
        if len(opened) > 6:  # a few flushes fit, then the disk is full
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_open(recorder)

    monkeypatch.setattr(hdf5.Recorder, "_open", filling)
    status = main(["run", str(PROTOCOL), "--record", str(path), "--json"])
    out, err = capsys.readouterr()
    summary = json.loads(out.splitlines()[-1])
    assert status == 0 and summary["ok"] and summary["final_state"] == "done"
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1
    assert "No space left on device" in warnings[0] and "stopped at t = " in warnings[0]
    assert "Traceback" not in err
    assert summary["recording"] in warnings[0]
    kept = load(path)  # readable: the ticks of the flushes before the disk filled
    assert 0 < len(kept) < summary["ticks"]
    assert kept.summary is None


def test_force_never_writes_through_a_symbolic_link(tmp_path, capsys):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    link = tmp_path / "run.h5"
    link.symlink_to(target)
    status = main(["run", str(PROTOCOL), "--record", str(link), "--force", "--max-time", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "symbolic link" in err[0]
    assert target.read_text() == "keep me" and link.is_symlink()


@pytest.mark.parametrize("which", ["protocol", "rig", "sim"])
def test_force_never_overwrites_an_input_of_the_run(tmp_path, capsys, which):
    for name in ("pick_place.yaml",):
        (tmp_path / name).write_text(PROTOCOL.read_text(encoding="utf-8").replace(
            "../config/", f"{ROOT}/config/"), encoding="utf-8")
    protocol = tmp_path / "pick_place.yaml"
    rig, sim = tmp_path / "rig.yaml", tmp_path / "sim.yaml"
    rig.write_text((ROOT / "config" / "rig.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    sim.write_text((ROOT / "config" / "sim.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    record = {"protocol": protocol, "rig": rig, "sim": sim}[which]
    before = record.read_bytes()
    status = main(["run", str(protocol), "--config", str(rig), "--sim", str(sim),
                   "--record", str(tmp_path / ".." / tmp_path.name / record.name), "--force",
                   "--max-time", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "of this run: refusing to overwrite it" in err[0]
    assert record.read_bytes() == before
