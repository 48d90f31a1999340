"""Behaviour is kept across refactors: the pick-and-place (both schemes) and pyramid runs
reproduce, for seed 1, the summaries in ``tests/fixtures`` (wall-clock time aside). Retaken
whenever behaviour changes on purpose; last for issue 14's physics: assist's placing feedback
only decreases and the vertical stop holds the stage where the force crossed F0, x_CP
latches on the low-passed amplitude, the y guide's anchor ramps to the grasp line (no
clamp is left in the summaries), z_PO is the height of the deepest pull, and a lost sphere
is found again (coarse positioning, fresh alignments, A0 re-sampled when a tip is not
free); then for the bench failures of issue 14 (7): the piezotube parked at the +x end of its
travel during coarse positioning; then, merged together, issue 14 (3)'s compliant grip (the
published trace's travel and residual, the tips' snap onto the glass after release, the
release in a pocket, the stop that comes to rest) and issue 17 (4)'s default estimator
drifting; then the pocket and push failures of bench pyramid: a tip parts along the side
that runs clear longer, the motorized stage parts from its readback after a jog by hand,
a push stops where the touch is felt (the feel run 15 ms shorter, the pyramid 0.19 s; every
placement within 1 nm of before); then, merged together: the drifting fit's priors read
from rig.yaml (Tip II's creep σ 1.15 → 1.155 nm/s per axis), the pull-off also taken where
the force stops following the lift, issue 14's adhering sphere–sphere contact (the
pyramid's s4 stays where it is set down instead of sliding into its true pocket), and the
radius fit's posterior replacing the scene's radius instead of being fused again with the
prior it already used; then the survey of the pocket's tops before sphere 4 is aligned, and
a push towards a relative target seeking its touch past the target (both on the merged
tree: the pyramid 9.4 s longer, s3 69.6 → 22.7 nm, now touching sphere 2; s4 49.2 → 32.9 nm;
s1, s2 and the pick-and-place summaries unchanged); then the push slowed in its seek band
(``push.seek``: the pyramid 1.7 s longer, s3 22.7 nm as before, s4 32.9 → 41.0 nm, the
estimates' drift aged 1.7 s more; the pick-and-place summaries unchanged); then the survey's
tops with their σ aged by the drift to the survey's time (the pyramid 0.32 s shorter, s4
41.0 → 44.9 nm, s1–s3 placed where they were; the pick-and-place summaries unchanged)."""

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
