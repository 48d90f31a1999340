"""Replaying a recording (`--rig replay:PATH.h5`) and drawing figures from a recorded run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.records.figures import FIGURES
from dualtip.supervisor.records.hdf5 import load

ROOT = Path(__file__).resolve().parent.parent
PROTOCOL = str(ROOT / "protocols" / "pick_place.yaml")
HAPTIC = ("haptic_x_N", "haptic_y_N", "haptic_z_N")


def run_json(capsys, *args: str) -> tuple[int, dict]:
    status = main(["run", PROTOCOL, "--json", *args])
    return status, json.loads(capsys.readouterr().out.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def recorded(recorded_pick_place):
    return recorded_pick_place


def test_replay_with_the_same_couplings_reproduces_the_haptic_forces(recorded, tmp_path,
                                                                     capsys):
    again = tmp_path / "replay.h5"
    status, summary = run_json(capsys, "--rig", f"replay:{recorded}", "--record", str(again))
    original, replayed = load(recorded).ticks, load(again).ticks
    assert status == 0 and summary["final_state"] == "done"
    assert len(replayed["t_s"]) == len(original["t_s"])
    for column in HAPTIC:
        assert np.max(np.abs(original[column])) > 0.1
        np.testing.assert_allclose(replayed[column], original[column], rtol=0, atol=1e-9)


def test_replay_with_another_coupling_changes_only_that_feedback(recorded, tmp_path, capsys):
    variant = tmp_path / "variant.yaml"
    text = Path(PROTOCOL).read_text().replace("../config/", f"{ROOT}/config/")
    variant.write_text(text.replace(
        "    feedback: assist", "    feedback: assist\n    couplings: {alignI.explore.x: 'null'}"))
    again = tmp_path / "replay.h5"
    main(["run", str(variant), "--rig", f"replay:{recorded}", "--record", str(again), "--json"])
    capsys.readouterr()
    original, replayed = load(recorded).ticks, load(again).ticks
    explore = original["state"] == "task1.alignI.explore"
    assert explore.any()
    assert np.all(replayed["haptic_x_N"][explore] == 0.0)
    assert np.max(np.abs(original["haptic_x_N"][explore])) > 0.1
    np.testing.assert_array_equal(replayed["amplitude_I_m"], original["amplitude_I_m"])


def test_replay_of_a_missing_recording_is_bad_input(tmp_path, capsys):
    status = main(["run", PROTOCOL, "--rig", f"replay:{tmp_path / 'none.h5'}"])
    assert status == 2
    assert "no such recording" in capsys.readouterr().err


@pytest.mark.parametrize("figure", sorted(FIGURES))
def test_each_figure_renders_from_a_recorded_run(recorded, tmp_path, capsys, figure):
    out = tmp_path / f"{figure}.png"
    assert main(["plot", str(recorded), "--figure", figure, "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 10_000


def test_plot_of_a_missing_recording_is_bad_input(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none.h5"), "--figure", "pyramid"]) == 2
    assert "no such recording" in capsys.readouterr().err
