"""Behaviour is kept across refactors: the pick-and-place (both schemes) and pyramid runs
reproduce, for seed 1, the summaries in ``tests/fixtures`` (wall-clock time aside). Retaken
whenever behaviour changes on purpose; last when the scene estimate was merged and the
simulator's map and calibration errors were switched on (config/sim.yaml: 0.3 µm, 0.2 µm,
3 %): the truth moved off the map, the plans and the operator's screen came from the
estimate, and the summaries gained the estimate's and the judge's fields."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures"


@pytest.mark.parametrize(("fixture", "protocol", "options"), [
    ("summary_pick_place.json", "pick_place.yaml", []),
    ("summary_pick_place_feel.json", "pick_place.yaml", ["--feedback", "feel"]),
    ("summary_pyramid.json", "pyramid.yaml", []),
], ids=["pick_place-assist", "pick_place-feel", "pyramid"])
def test_run_reproduces_its_summary(cli_run, fixture, protocol, options):
    status, summary, _ = cli_run(protocol, *options)
    summary.pop("wall_time_s")
    expected = json.loads((FIXTURES / fixture).read_text())
    assert status == 0
    assert summary == expected
