"""The amplitude curve identified from a tip's approach: the touch from the force line, a
monotone gap(A) spline, and how well a run's curves match the simulator's response."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from dualtip.supervisor.estimation.amplitude import (
    AmplitudeCurve,
    Approach,
    fit_approach,
    touch_height,
)
from dualtip.supervisor.run import RunOptions, prepare

ROOT = Path(__file__).resolve().parent.parent
NM = 1e-9
A0 = 0.4e-6
K_N = 2.8


def response(gap: np.ndarray) -> np.ndarray:
    """A smooth monotone test response (not the simulator's): A0 far out, ≈ 95 nm at touch,
    towards 20 nm pressed."""
    return 20 * NM + (A0 - 20 * NM) / (1.0 + np.exp(-(gap - 120 * NM) / (60 * NM)))


def descent(z_noise: float, seed: int = 0, slope_error: float = 0.0) -> Approach:
    """A synthetic approach at 0.5 µm/s onto a substrate touched at z = 40 nm."""
    rng = np.random.default_rng(seed)
    z = np.arange(0.6e-6, -0.1e-6, -0.5e-9)
    gap = z - 40 * NM
    amplitude = response(gap) + rng.normal(0.0, 2 * NM, len(z))
    force = K_N * (1 + slope_error) * np.maximum(0.0, -gap) + rng.normal(0.0, 1e-9, len(z))
    approach = Approach(free_force=0.0, block=16)
    for row in zip(z + rng.normal(0.0, z_noise, len(z)), amplitude, force, strict=True):
        approach.add(*row)
    return approach


@pytest.mark.parametrize(("z_noise", "tolerance"), [pytest.param(0.0, 1 * NM, id="commanded"),
                                                    pytest.param(12.5 * NM, 6 * NM,
                                                                 id="motorized-readback")])
def test_the_touch_and_the_curve_come_back_from_a_noisy_approach(z_noise, tolerance):
    approach = descent(z_noise)
    assert len(approach) == 1400  # grown past its capacity
    touch, curve = fit_approach(approach, high=0.85 * A0, stiffness=K_N)
    assert touch == pytest.approx(40 * NM, abs=tolerance)
    window = np.linspace(0.15 * A0, 0.70 * A0, 30)
    true_gap = 120 * NM - 60 * NM * np.log((A0 - 20 * NM) / (window - 20 * NM) - 1.0)
    assert np.abs(curve.gap(window) - true_gap).max() < tolerance + 2 * NM
    assert curve.touch_amplitude == pytest.approx(float(response(np.array(0.0))), abs=3 * NM)


def test_a_miscalibrated_stiffness_moves_the_touch_by_little():
    """The force line's slope 5 % off the calibrated stiffness: the prior gives way."""
    touch = touch_height(*descent(0.0, slope_error=0.05).samples.T[[0, 2]], 0.0, K_N)
    assert touch == pytest.approx(40 * NM, abs=1 * NM)


def test_the_curve_is_monotone_and_converts_both_ways():
    gaps = np.linspace(-60 * NM, 500 * NM, 600)
    curve = AmplitudeCurve.fit(gaps, response(gaps), high=0.85 * A0)
    assert np.all(np.diff(curve.gaps) >= 0) and np.all(np.diff(curve.amplitudes) > 0)
    for gap in (0.0, 100 * NM, 200 * NM):
        assert curve.gap(curve.amplitude(gap)) == pytest.approx(gap, abs=0.5 * NM)
    assert curve.scaled(1.05).gap(200 * NM) == pytest.approx(1.05 * curve.gap(200 * NM))
    assert curve.slope(curve.amplitude(120 * NM)) == pytest.approx(
        (A0 - 20 * NM) / (4 * 60 * NM), rel=0.05)


def test_an_approach_that_never_pressed_is_refused():
    approach = Approach()
    for z in np.arange(0.6e-6, 0.2e-6, -1e-9):
        approach.add(z, A0, 0.0)
    with pytest.raises(ValueError, match="never pressed"):
        fit_approach(approach, high=0.85 * A0, stiffness=K_N)


def test_too_few_samples_for_a_curve_are_refused():
    with pytest.raises(ValueError, match="samples"):
        AmplitudeCurve.fit(np.linspace(0, 1e-7, 10), np.linspace(1e-7, 2e-7, 10), high=A0)


# -- on the simulated rig: the fitted curves against the simulator's own response ------------


def _approach_truth(seed: int):
    """Coarse positioning of the pick-and-place protocol; per tip, the measured amplitude
    and the true gap at every tick of its descent (the simulator's truth, for scoring)."""
    truth: dict[str, list[tuple[float, float]]] = {"I": [], "II": []}

    def observe(reading, sig, handle, cmd):
        state = run.supervisor.state
        for tip in truth:
            if state.endswith(f"lower{tip}"):
                gap, _ = run.evaluator.world.nearest_surface(tip)
                truth[tip].append((gap, sig.amplitude))

    run = prepare(RunOptions(protocol=ROOT / "protocols" / "pick_place.yaml", seed=seed),
                  observers=(observe,))
    loop, sup, clock = run.loop, run.supervisor, run.setup.clock
    loop.start()
    deadline = clock.now()
    while sup.state.startswith("task1.coarse") and deadline < 20.0:
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
    return run.supervisor.run.tasks[0], {tip: np.array(v) for tip, v in truth.items()}


@pytest.mark.parametrize("seed", [1, 2], ids=lambda s: f"seed{s}")
def test_the_fitted_curves_match_the_simulated_response_over_the_guide_window(seed):
    """Binned by true gap (10 nm), the curve's gap at each bin's mean amplitude is within a
    few nm of the bin's true gap wherever the amplitude is in the guide window: Tip II
    (commanded positions) to 5 nm, Tip I (a 12.5 nm rms readback) to 10 nm."""
    task, truth = _approach_truth(seed)
    free = task.free_amplitude
    for tip, tolerance in (("II", 5 * NM), ("I", 10 * NM)):
        gap, amplitude = truth[tip].T
        curve = task.amplitude_curves[tip]
        bins = np.floor(gap / (10 * NM))
        errors = []
        for b in np.unique(bins):
            inside = bins == b
            mean_a = amplitude[inside].mean()
            if inside.sum() >= 5 and 0.15 * free[tip] <= mean_a <= 0.70 * free[tip]:
                errors.append(curve.gap(mean_a) - gap[inside].mean())
        assert len(errors) >= 10, f"Tip {tip}: the descent crossed the window"
        assert np.abs(errors).max() < tolerance, f"Tip {tip}: {np.round(errors, 10)}"


def test_a_fitted_curve_knows_its_own_gap_errors():
    """40 curves fitted to exact gaps read through a 12.5 nm rms readback (Tip I's):
    the spread of their gap errors at three window amplitudes, and of the difference
    between two of them (what a sphere fit feels), is what `gap_factor` predicts (within
    0.7–1.4×); a curve built from a table has no factor."""
    amplitudes = np.array([0.3, 0.55, 0.68]) * A0
    true_gap = 120 * NM - 60 * NM * np.log((A0 - 20 * NM) / (amplitudes - 20 * NM) - 1.0)
    errors, predicted = [], []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        gap = np.arange(0.6e-6, -0.1e-6, -0.5e-9)
        amplitude = response(gap) + rng.normal(0.0, 2 * NM, len(gap))
        curve = AmplitudeCurve.fit(gap + rng.normal(0.0, 12.5 * NM, len(gap)), amplitude,
                                   high=0.85 * A0)
        errors.append(curve.gap(amplitudes) - true_gap)
        factor = curve.gap_factor(amplitudes)
        predicted.append(factor @ factor.T)
    errors, covariance = np.array(errors), np.mean(predicted, axis=0)
    spread = np.sqrt(np.mean(errors**2, axis=0))
    ratio = spread / np.sqrt(np.diag(covariance))
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio
    difference = np.sqrt(np.mean((errors[:, 2] - errors[:, 1]) ** 2))
    expected = np.sqrt(covariance[2, 2] + covariance[1, 1] - 2 * covariance[1, 2])
    assert 0.7 < difference / expected < 1.4
    assert AmplitudeCurve(curve.amplitudes, curve.gaps).gap_factor(amplitudes) is None


def test_an_approach_stores_in_place_within_a_block_and_never_copies_a_full_one():
    approach = Approach(free_force=1e-9, block=4)
    first = approach._block
    rows = [(1e-6 - k * 1e-9, 3e-7 - k * 1e-10, k * 1e-9) for k in range(10)]
    for row in rows[:4]:
        approach.add(*row)
    assert approach._block is first and approach.capacity == 4, "within capacity: no new block"
    for row in rows[4:]:
        approach.add(*row)
    assert approach._blocks[0] is first and approach.capacity == 12, "full blocks kept as they are"
    assert np.array_equal(first, np.array(rows[:4]))
    assert len(approach) == 10 and np.array_equal(approach.samples, np.array(rows))


def test_a_pickled_approach_has_the_same_samples():
    import pickle

    approach = descent(12.5 * NM)
    restored = pickle.loads(pickle.dumps(approach, protocol=5))
    assert restored.free_force == approach.free_force
    assert np.array_equal(restored.samples, approach.samples)
    assert len(restored) == len(approach) > Approach.BLOCK


@pytest.mark.parametrize("factor", [0.97, 1.0, 1.25])
def test_a_scaled_curve_converts_as_a_curve_built_from_its_tables(factor):
    curve = fit_approach(descent(0.0), high=0.85 * A0, stiffness=K_N)[1]
    scaled = curve.scaled(factor)
    built = AmplitudeCurve(curve.amplitudes, curve.gaps * factor)
    gaps = np.linspace(-20 * NM, 300 * NM, 41)
    assert np.array_equal(scaled.amplitude(gaps), built.amplitude(gaps))
    assert scaled.touch_amplitude == built.touch_amplitude
    assert np.array_equal(scaled.gap(curve.amplitudes), curve.gaps * factor)


def test_a_curve_scaled_by_a_negative_factor_is_refused():
    curve = fit_approach(descent(0.0), high=0.85 * A0, stiffness=K_N)[1]
    with pytest.raises(ValueError, match="must not decrease"):
        curve.scaled(-1.0)
