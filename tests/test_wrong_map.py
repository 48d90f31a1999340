"""The map is not the truth (SPEC §7): with the simulator's spheres moved off the protocol's
map (``sim.yaml`` ``map_offsets``), the supervisor still places them, because it plans from
what it measured; and success is judged by the truth, within each task's tolerance."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml
from dualtip.supervisor.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
PICK_OFFSET = ["0.4 um", "-0.3 um"]
"""0.5 µm off the map: what a microscope's reading allows."""
PYRAMID_OFFSETS = {"s1": ["0.4 um", "-0.3 um"], "s2": ["-0.3 um", "0.4 um"],
                   "s3": ["0.3 um", "0.4 um"], "s4": ["-0.4 um", "-0.3 um"]}


def run(tmp_path, protocol: str, offsets: dict, capsys, **task_extra) -> tuple[int, dict]:
    data = yaml.safe_load((ROOT / "protocols" / protocol).read_text())
    data["rig"], data["sim"] = str(ROOT / "config" / "rig.yaml"), str(ROOT / "config" / "sim.yaml")
    data["sim_overrides"] = {"map_offsets": offsets}
    for task in data["tasks"]:
        task.update(task_extra)
    path = tmp_path / protocol
    path.write_text(yaml.safe_dump(data))
    status = main(["run", str(path), "--json"])
    return status, json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_a_sphere_half_a_micrometre_off_the_map_is_placed_within_100_nm(tmp_path, capsys):
    status, summary = run(tmp_path, "pick_place.yaml", {"s1": PICK_OFFSET}, capsys)
    (task,) = summary["tasks"]
    assert (status, summary["ok"], task["outcome"]) == (0, True, "placed")
    assert task["error_nm"] <= 100.0
    assert math.dist(task["estimate_m"], task["final_m"]) <= 100e-9, (
        "the supervisor knows where it put the sphere")
    assert task["estimate_source"]["x"] == task["estimate_source"]["y"] == "placement"
    assert all(s < 100e-9 for s in task["estimate_sigma_m"][:2])


def test_beyond_its_tolerance_a_sphere_is_misplaced_and_the_run_fails(tmp_path, capsys):
    status, summary = run(tmp_path, "pick_place.yaml", {"s1": PICK_OFFSET}, capsys,
                          tolerance="1 nm")
    (task,) = summary["tasks"]
    assert task["tolerance_nm"] == pytest.approx(1.0)
    assert task["error_nm"] > 1.0
    assert (task["outcome"], summary["ok"], summary["final_state"]) == ("misplaced", False,
                                                                        "done")
    assert summary["reason"].startswith("misplaced: s1")
    assert status == 1


def test_the_pyramid_is_built_with_every_sphere_off_the_map(tmp_path, capsys):
    status, summary = run(tmp_path, "pyramid.yaml", PYRAMID_OFFSETS, capsys)
    assert (status, summary["ok"], summary["final_state"]) == (0, True, "done")
    tasks = {t["sphere"]: t for t in summary["tasks"]}
    assert {s: t["outcome"] for s, t in tasks.items()} == {
        "s1": "placed", "s2": "placed", "s3": "pushed", "s4": "placed"}
    assert all(t["error_nm"] <= 150.0 for t in tasks.values())
    assert tasks["s4"]["pocket_nm"] <= 100.0
    for sphere in ("s2", "s3", "s4"):
        assert tasks[sphere]["true_target_m"] is not None, "judged against the true spheres"
