"""Coarse positioning: the automatic substrate detection leaves both tips at h0."""

from __future__ import annotations

from pathlib import Path

import pytest
from dualtip.supervisor.run import RunOptions, prepare

ROOT = Path(__file__).resolve().parent.parent
COARSE = [f"task1.coarse.{leaf}" for leaf in ("place", "level", "lowerII", "retractII",
                                              "calibrate", "lowerI", "retractI")]


def run_until_aligning(seed: int, **extra):
    """Run the pick-and-place protocol until coarse positioning has ended (``extra``:
    ``RunOptions.extra``, e.g. sim overrides)."""
    run = prepare(RunOptions(protocol=ROOT / "protocols" / "pick_place.yaml", seed=seed,
                             extra=extra))
    loop, sup = run.loop, run.supervisor
    loop.start()
    clock = run.setup.clock
    deadline = clock.now()
    while sup.state.startswith("task1.coarse") and deadline < 20.0:
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
    return run


@pytest.mark.parametrize("seed", [0, 1, 2, 3], ids=lambda s: f"seed{s}")
def test_substrate_detection_leaves_both_tips_at_h0(seed):
    run = run_until_aligning(seed)
    world, h0 = run.evaluator.world, run.loaded.rig.alignment.h0
    entered = [dest for _, _, _, dest in run.events]
    assert entered[:len(COARSE)] == COARSE
    for tip in ("I", "II"):
        height = world.tip_in_sample(tip)[2]
        assert abs(height - h0) < 50e-9, f"Tip {tip} at {height * 1e9:.0f} nm"


def test_free_amplitude_is_measured_before_lowering():
    """With the photodiodes' calibration exact, A0 is read to 5 nm of the sim's own."""
    run = run_until_aligning(0, sim_overrides={"calibration_spread": 0})
    free = run.supervisor.run.tasks[0].free_amplitude
    assert set(free) == {"I", "II"}
    for tip in ("I", "II"):
        assert free[tip] == pytest.approx(0.4e-6, abs=5e-9)
