"""The Must-show of issue 5: ``dualtip run protocols/pyramid.yaml --json`` builds the pyramid."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
PROTOCOL = ROOT / "protocols" / "pyramid.yaml"
R = 2.5e-6


@pytest.fixture(scope="module")
def pyramid(cli_run):
    """One headless run of the pyramid (the session's): (exit status, summary)."""
    status, summary, _ = cli_run("pyramid.yaml")
    return status, summary


def test_the_protocol_validates(capsys):
    assert main(["validate", str(PROTOCOL)]) == 0, capsys.readouterr()


def test_the_run_exits_0_in_done(pyramid):
    status, summary = pyramid
    assert status == 0
    assert (summary["ok"], summary["final_state"]) == (True, "done")


def test_every_sphere_is_placed_or_pushed_within_150_nm(pyramid):
    _, summary = pyramid
    outcomes = {t["sphere"]: (t["kind"], t["outcome"]) for t in summary["tasks"]}
    assert outcomes == {"s1": ("pick_place", "placed"), "s2": ("pick_place", "placed"),
                        "s3": ("push", "pushed"), "s4": ("pick_place", "placed")}
    for task in summary["tasks"]:
        x, y, _ = task["final_m"]
        tx, ty, _ = task["target_m"]
        assert math.hypot(x - tx, y - ty) <= 150e-9, task["sphere"]
        assert task["error_nm"] <= 150.0


def test_the_first_layer_touches_and_the_top_sphere_rests_where_it_was_set_down(pyramid):
    _, summary = pyramid
    final = {t["sphere"]: t["final_m"] for t in summary["tasks"]}
    radius = {t["sphere"]: t["radius_m"] for t in summary["tasks"]}  # true, off the map's
    layer = ("s1", "s2", "s3")
    for sphere in layer:
        assert final[sphere][2] == pytest.approx(radius[sphere], abs=1e-9)
    def gap(a, b):
        return math.dist(final[a], final[b]) - radius[a] - radius[b]

    assert all(gap(a, b) >= -1e-9 for a, b in (("s1", "s2"), ("s1", "s3"), ("s2", "s3")))
    assert gap("s1", "s2") <= 150e-9  # placed touching s1
    # pushed along its own line until it first touches one of them: the other is as near as
    # the truth off the map leaves it
    assert min(gap("s3", "s1"), gap("s3", "s2")) <= 150e-9
    assert max(gap("s3", "s1"), gap("s3", "s2")) <= 0.5e-6
    # set down where the estimate puts the pocket, s4 adheres where it touched (issue 14):
    # on the layer, within the tolerance of its true pocket, not slid into it
    top = final["s4"]
    gaps = [math.dist(top, final[s]) - radius["s4"] - radius[s] for s in layer]
    assert min(gaps) == pytest.approx(0.0, abs=1e-9), "touching the layer"
    assert min(gaps) >= -1e-9
    assert top[2] > max(final[s][2] for s in layer) + radius["s4"], "s4 rests on the layer"
    pocket = {t["sphere"]: t for t in summary["tasks"]}["s4"]["pocket_nm"]
    assert 20.0 < pocket <= 150.0
