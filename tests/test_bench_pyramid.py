"""``dualtip bench pyramid``: the randomized pyramid's geometry, its validity, one short trial."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from dualtip.supervisor.bench.pyramid import CLEARANCE, PUSH, PlanRefused, pyramid_protocol
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.estimation.layout import pocket
from dualtip.supervisor.estimation.targets import resolve
from dualtip.supervisor.inputs.protocol import Protocol
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model

ROOT = Path(__file__).resolve().parent.parent

SEEDS = (0, 1, 3, 4, 6)
"""Seeds whose pyramids can be planned."""
FIELDS = {"success_rate", "trials", "failures", "per_sphere_sim_time_median_s",
          "sim_time_median_s", "wall_time_median_s", "rtf", "rtf_median",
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
    assert result["success_rate"] in (0.0, 1.0)
    assert len(result["failures"]) == round(1 - result["success_rate"])
    assert set(result["per_sphere_sim_time_median_s"]) == {"s1", "s2", "s3", "s4"}
    assert all(t > 0 for t in result["per_sphere_sim_time_median_s"].values())
    assert result["sim_time_median_s"] == pytest.approx(
        sum(result["per_sphere_sim_time_median_s"].values()), rel=0.01)
    assert result["rtf"] > 1
    assert 0 <= result["placement_error_median_nm"] <= result["placement_error_p95_nm"]
