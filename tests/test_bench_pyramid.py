"""``dualtip bench pyramid``: the randomized pyramid's geometry, its validity, one short trial."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from dualtip.supervisor.bench.pyramid import (
    CLEARANCE,
    PUSH,
    PlanRefused,
    pyramid_protocol,
    summarise_trials,
)
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.estimation.layout import pocket
from dualtip.supervisor.estimation.targets import resolve
from dualtip.supervisor.inputs.protocol import Protocol
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model

ROOT = Path(__file__).resolve().parent.parent

SEEDS = (0, 1, 3, 4, 6)
"""Seeds whose pyramids can be planned."""
FIELDS = {"success_rate", "trials", "failures", "per_sphere_sim_time_median_s",
          "sim_time_median_s", "wall_time_median_s", "rtf", "rtf_median", "rtf_cpu",
          "placement_error_median_nm", "placement_error_p95_nm",
          "placement_error_median_nm_per_sphere", "feedback"}


def _layout(document):
    """Spheres and tasks by id, radii, and each target resolved on the map as the tasks
    before it leave it (as ``dualtip validate`` does)."""
    spheres = {s["id"]: s for s in document["scene"]["spheres"]}
    tasks = {t["sphere"]: t for t in document["tasks"]}
    radius = {k: s["radius"] for k, s in spheres.items()}
    where = {k: ((*s["position"], s["radius"]), s["radius"]) for k, s in spheres.items()}
    target = {}
    for task in Protocol.model_validate(document).tasks:
        point = resolve(task, where)
        where[task.sphere] = (point, radius[task.sphere])
        target[task.sphere] = np.array(point[:2])
    return spheres, tasks, radius, target


@pytest.mark.parametrize("seed", SEEDS, ids=[f"seed{s}" for s in SEEDS])
def test_the_first_layer_touches_and_the_pocket_touches_all_three(seed):
    _, _, radius, target = _layout(pyramid_protocol(seed))
    assert all(2e-6 <= r <= 3e-6 for r in radius.values())
    for a, b in itertools.combinations(("s1", "s2", "s3"), 2):
        centres = [(*target[k], radius[k]) for k in (a, b)]
        if (a, b) == ("s1", "s2"):  # set down: clear of the other's overhang on the way
            gap = math.dist(target[a], target[b]) - radius[a] - radius[b]
        else:  # pushed along the substrate into contact
            gap = math.dist(*centres) - radius[a] - radius[b]
        assert gap == pytest.approx(CLEARANCE, abs=1e-12), (a, b)
    assert target["s4"] == pytest.approx([0.0, 0.0])
    top_z = None
    for sphere in ("s1", "s2", "s3"):
        reach = radius[sphere] + radius["s4"]
        horizontal = float(np.linalg.norm(target[sphere]))
        z = radius[sphere] + math.sqrt(reach**2 - horizontal**2)
        top_z = top_z or z
        assert z == pytest.approx(top_z, abs=1e-12), "touches all three at one height"
    assert top_z > max(radius[s] for s in ("s1", "s2", "s3"))


def test_pocket_is_the_trilateration_of_three_spheres():
    centres = np.array([[0.0, 0.0, 2e-6], [5e-6, 0.0, 3e-6], [2e-6, 4e-6, 2.5e-6]])
    radii = (2e-6, 3e-6, 2.5e-6)
    top = np.array(pocket(list(zip(centres, radii, strict=True)), 2.2e-6))
    distances = np.linalg.norm(centres - top, axis=1)
    assert distances == pytest.approx([r + 2.2e-6 for r in radii], abs=1e-15)
    assert top[2] > centres[:, 2].max()


@pytest.mark.parametrize("seed", SEEDS, ids=[f"seed{s}" for s in SEEDS])
def test_the_push_goes_along_plus_x_into_the_notch_and_sphere_4_asks_a_transport_height(seed):
    spheres, tasks, _, target = _layout(pyramid_protocol(seed))
    start = np.array(spheres["s3"]["position"])
    assert target["s3"] - start == pytest.approx([PUSH, 0.0], abs=1e-12)
    assert target["s3"][1] == pytest.approx(target["s2"][1]), "level with sphere 2"
    assert tasks["s3"]["target"] == {"touching": ["s1", "s2"], "gap": CLEARANCE}
    assert tasks["s4"]["target"] == {"pocket": ["s1", "s2", "s3"]}
    assert tasks["s4"]["place_on"] == "spheres"
    assert "k_z" not in tasks["s4"], "k_z is set on the rig at pull-off, not planned"
    rig = load_model(RigConfig, ROOT / "config" / "rig.yaml")
    lift = rig.stages.nanostage.travel[2] / 2 + rig.alignment.stack_level
    assert lift - 0.5e-6 < tasks["s4"]["transport_height"] < lift, "within the z travel"


def test_the_generator_is_deterministic_per_seed():
    assert pyramid_protocol(3) == pyramid_protocol(3)
    assert pyramid_protocol(3) != pyramid_protocol(4)


def test_a_pyramid_too_tall_for_the_z_travel_is_refused_with_its_reason():
    rig = load_model(RigConfig, ROOT / "config" / "rig.yaml",
                     {"alignment": {"stack_level": 0.0}})
    with pytest.raises(PlanRefused, match=r"s4 .* must pass"):
        pyramid_protocol(2, rig=rig)
    assert pyramid_protocol(2)["tasks"][3]["place_on"] == "spheres", (
        "with the stack level the same pyramid fits the z travel")


@pytest.mark.parametrize("seed", SEEDS, ids=[f"seed{s}" for s in SEEDS])
def test_the_generated_protocols_validate(seed, tmp_path, capsys):
    path = tmp_path / "pyramid.yaml"
    path.write_text(yaml.safe_dump(pyramid_protocol(seed)))
    assert main(["validate", str(path)]) == 0, capsys.readouterr()


def test_one_bench_trial_prints_every_field(capsys):
    assert main(["bench", "pyramid", "--trials", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(result) >= FIELDS
    assert (result["trials"], result["feedback"]) == (1, "assist")
    assert (result["success_rate"], result["failures"]) == (1.0, []), "seed 0's pyramid"
    assert set(result["per_sphere_sim_time_median_s"]) == {"s1", "s2", "s3", "s4"}
    assert all(t > 0 for t in result["per_sphere_sim_time_median_s"].values())
    assert result["sim_time_median_s"] == pytest.approx(
        sum(result["per_sphere_sim_time_median_s"].values()), rel=0.01)
    assert result["rtf"] == result["rtf_median"] == pytest.approx(
        result["sim_time_median_s"] / result["wall_time_median_s"])
    assert 0 <= result["placement_error_median_nm"] <= result["placement_error_p95_nm"]


def _trial(seed, ok, sim, wall, errors, times=None, cpu=None):
    return {"seed": seed, "ok": ok, "planned": True, "reason": None if ok else "s4 lost",
            "sim_time_s": sim, "wall_time_s": wall, "errors_nm": errors,
            "task_times_s": times or {}} | ({} if cpu is None else {"cpu_time_s": cpu})


def test_the_figures_of_known_trials():
    trials = [
        _trial(1, True, 30.0, 1.0, {"s1": 10.0, "s2": 20.0}, {"s1": 10.0, "s2": 20.0}),
        _trial(2, False, 50.0, 4.0, {"s1": 30.0}, {"s1": 20.0}),
        {"seed": 3, "ok": False, "planned": False, "reason": "lost: its worker died"},
    ]
    result = summarise_trials(trials, "feel")
    assert (result["trials"], result["success_rate"]) == (3, pytest.approx(1 / 3))
    assert result["failures"] == [{"seed": 2, "reason": "s4 lost"},
                                  {"seed": 3, "reason": "lost: its worker died"}]
    assert result["rtf"] == 80.0 / 5.0, "total simulated over total wall time"
    assert result["rtf_median"] == (30.0 + 12.5) / 2
    assert (result["sim_time_median_s"], result["wall_time_median_s"]) == (40.0, 2.5)
    assert result["placement_error_median_nm"] == 20.0
    assert result["placement_error_p95_nm"] == pytest.approx(29.0)
    assert result["placement_error_median_nm_per_sphere"] == {"s1": 20.0, "s2": 20.0,
                                                             "s3": None, "s4": None}
    assert result["per_sphere_sim_time_median_s"] == {"s1": 15.0, "s2": 20.0, "s3": None,
                                                      "s4": None}


def test_rtf_by_cpu_is_total_simulated_over_total_cpu_time_of_every_run_trial():
    trials = [_trial(1, True, 30.0, 3.0, {}, cpu=1.0), _trial(2, True, 50.0, 9.0, {}, cpu=1.5),
              {"seed": 3, "ok": False, "planned": False, "reason": "unplannable: s4"}]
    assert summarise_trials(trials, "assist")["rtf_cpu"] == 80.0 / 2.5
    trials[1].pop("cpu_time_s")
    assert summarise_trials(trials, "assist")["rtf_cpu"] is None, "a run trial without CPU time"
