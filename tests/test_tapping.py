"""The simulated amplitude curve (SPEC §4): A0 far away, A_CP at touch, towards ≈ 20 nm
pressed, smooth and monotonic — and not the amplitude law the supervisor's estimators use."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.tapping import AmplitudeCurve
from pydantic import ValidationError

NM = 1e-9


@pytest.fixture(scope="module")
def curve(sim_config) -> AmplitudeCurve:
    return AmplitudeCurve(sim_config.tapping)


@pytest.mark.parametrize("gap", [0.5e-6, 0.55e-6, 1e-6, 10e-6], ids=["0.5um", "h0", "1um", "10um"])
def test_the_amplitude_is_free_far_from_the_surface(curve, sim_config, gap):
    assert curve(gap) == sim_config.tapping.free_amplitude


def test_the_amplitude_at_touch_is_the_full_contact_amplitude(curve, rig_config):
    assert curve(0.0) == pytest.approx(rig_config.couplings.A_CP, abs=2 * NM)


def test_the_amplitude_falls_below_a_cp_only_when_pressed(curve, rig_config):
    a_cp = rig_config.couplings.A_CP
    assert curve(2 * NM) > a_cp
    assert curve(-2 * NM) < a_cp


@pytest.mark.parametrize("pressed", [1e-6, 2e-6], ids=["1um", "2um"])
def test_pressing_on_approaches_the_residual(curve, sim_config, pressed):
    residual = sim_config.tapping.residual
    assert residual < curve(-pressed) < residual + 1 * NM
    assert residual == pytest.approx(20 * NM)


def test_the_curve_is_monotonic_and_smooth(curve, sim_config):
    gaps = np.linspace(-1e-6, 0.6e-6, 16001)  # 0.1 nm steps
    amplitudes = np.array([curve(g) for g in gaps])
    free = sim_config.tapping.free_amplitude
    rising = gaps < 0.45e-6
    assert np.all(np.diff(amplitudes[rising]) > 0.0), "strictly increasing below the onset"
    assert np.all(np.diff(amplitudes) >= 0.0)
    slopes = np.diff(amplitudes) / np.diff(gaps)
    assert slopes.max() <= 1.0 + 1e-9
    assert np.abs(np.diff(slopes)).max() < 1e-3, "no kink: the slope is continuous"
    assert amplitudes.max() == free


def test_the_curve_is_not_the_estimators_straight_line(curve, sim_config):
    """The supervisor's models (known_radius, the substrate retract, the push detector) take
    the amplitude as the gap, clipped to A0; the simulator's curve is another function."""
    free = sim_config.tapping.free_amplitude
    assert curve(0.0) == pytest.approx(100 * NM, abs=2 * NM)  # touch: A_CP, not 0
    window = [g for g in np.linspace(0.0, 0.6e-6, 601) if 0.15 * free <= curve(g) <= 0.70 * free]
    assert max(abs(curve(g) - g) for g in window) > 40 * NM  # in the guide's window
    assert curve(free) < free - 15 * NM  # no clipped corner at A0


def test_the_curve_keeps_the_sizes_the_rig_is_calibrated_for(curve, rig_config, sim_config):
    """Close to the straight line where the substrate detection reads heights (A0 − 40 nm),
    so the tips still land at h0 (the supervisor's model is not yet identified on the rig)."""
    drop = sim_config.tapping.free_amplitude - rig_config.alignment.detect_drop
    gap = next(g for g in np.linspace(0.2e-6, 0.5e-6, 30001) if curve(g) >= drop)
    assert abs(curve(gap) - gap) < 5 * NM


@pytest.mark.parametrize(("key", "value"), [
    ("touch_amplitude", "10 nm"), ("touch_amplitude", "0.35 um"), ("residual", "0.2 um"),
], ids=["touch-below-residual", "touch-in-the-onset", "residual-above-touch"])
def test_the_amplitudes_must_be_ordered(sim_config, key, value):
    data = sim_config.model_dump()
    data["tapping"][key] = value
    with pytest.raises(ValidationError, match="residual < touch_amplitude"):
        SimConfig.model_validate(data)


def test_pairwise_gaps_of_a_stroke_give_distinct_amplitudes(curve):
    """The intermittent-contact range resolves gaps: 50 nm apart, amplitudes differ by more
    than 10 × the 2 nm noise."""
    amplitudes = [curve(g) for g in np.arange(0.0, 0.35e-6, 50 * NM)]
    assert all(b - a > 20 * NM for a, b in itertools.pairwise(amplitudes))


def test_the_free_shortcut_gives_exactly_what_the_formula_gives(sim_config):
    fast, formula = AmplitudeCurve(sim_config.tapping), AmplitudeCurve(sim_config.tapping)
    formula._beyond = np.inf  # always through the logarithms
    near = fast._beyond * (1.0 + np.linspace(-1e-3, 1e-3, 2001))
    for gap in itertools.chain(np.linspace(0.3e-6, 1.2e-6, 4001), near):
        assert fast(float(gap)) == formula(float(gap)), gap
    assert 0.49e-6 < fast._beyond < 0.6e-6, "the shortcut starts past the fade into A0"
