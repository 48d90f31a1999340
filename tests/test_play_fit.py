"""Identifying the piezotube's play model from a sweep (`estimation.play_fit`)."""

from __future__ import annotations

import numpy as np
import pytest
from dualtip.plugins.sim.stages import Piezotube
from dualtip.supervisor.estimation.play_fit import PlayFitter, play_states

LEG, SPEED, DT = 1.5e-6, 5e-6, 1e-3


def sweep(width: float, span: float, gain: float, noise: float, seed: int = 0,
          drift: float = 0.0):
    """The simulated tube driven down, up and down by ``LEG``; the up and down legs'
    commands and positions (``gain`` times the tube's, plus a drift and noise)."""
    rng = np.random.default_rng(seed)
    tube = Piezotube(width=width, span=span, drift=0.0, rng=rng)
    c, t, rows, states = 0.0, 0.0, [], []
    for leg, target in enumerate((-LEG, 0.0, -LEG)):
        while c != target:
            c += min(max(target - c, -SPEED * DT), SPEED * DT)
            tube.command(0.0, 0.0, c)
            tube.step(DT)
            t += DT
            if leg:
                rows.append((c, gain * tube.position[2] + drift * t, t))
                states.append(tube._play[2])
    commands, positions, times = np.array(rows).T
    return commands, positions + rng.normal(0.0, noise, len(rows)), times, np.array(states)


def fitted(commands, positions, times, max_span=0.9 * LEG):
    fitter = PlayFitter(commands, positions, times, turn=-LEG, rising_before=False,
                        max_span=max_span)
    calls = 1
    while not fitter.advance():
        calls += 1
    return fitter, calls


def test_the_play_states_are_the_simulated_tube_s():
    commands, _, _, states = sweep(0.1, 1e-6, 1.0, 0.0)
    assert play_states(commands, 0.5e-6, -LEG, rising_before=False) == pytest.approx(
        states, abs=1e-15)


@pytest.mark.parametrize(("width", "span", "gain"), [
    pytest.param(0.10, 1.0e-6, 1.00, id="rig-yaml"),
    pytest.param(0.13, 1.2e-6, 1.04, id="30%-wider-longer-stronger"),
    pytest.param(0.30, 0.8e-6, 0.97, id="3x-wider"),
])
def test_the_model_comes_back_from_a_noisy_sweep(width, span, gain):
    commands, positions, times, _ = sweep(width, span, gain, noise=2e-9, seed=4, drift=2e-9)
    fitter, calls = fitted(commands, positions, times)
    fit = fitter.result
    assert fit.width == pytest.approx(width, abs=0.005)
    assert fit.span == pytest.approx(span, abs=20e-9)
    assert fit.gain == pytest.approx(gain, abs=0.005)
    assert fit.residual_rms == pytest.approx(2e-9, rel=0.2)
    assert not fitter.at_limit
    assert calls > 10, "spread over calls: a few candidates each"


def test_a_span_beyond_the_sweep_is_at_the_limit():
    commands, positions, times, _ = sweep(0.1, 1.4e-6, 1.0, noise=2e-9, seed=3)
    fitter, _ = fitted(commands, positions, times, max_span=0.9 * LEG)
    assert fitter.at_limit


def test_the_misfit_is_measured_against_the_residuals_white_part():
    """A model that fits leaves white noise; one whose spans cannot reach the tube's
    (here: half-widths up to 0.4 µm for a 1.4 µm span) leaves a smooth misfit on top."""
    commands, positions, times, _ = sweep(0.1, 1.0e-6, 1.0, noise=2e-9, seed=3)
    fit = fitted(commands, positions, times)[0].result
    assert fit.noise_rms == pytest.approx(2e-9, rel=0.1)
    assert fit.residual_rms / fit.noise_rms < 1.1
    commands, positions, times, _ = sweep(0.1, 1.4e-6, 1.0, noise=2e-9, seed=3)
    fit = fitted(commands, positions, times, max_span=0.8e-6)[0].result
    assert fit.residual_rms / fit.noise_rms > 1.15
