"""Eq. 3: the x feedback of alignment (plugins/couplings/amplitude_x.py)."""

import numpy as np
import pytest
from dualtip.plugins.couplings.amplitude_x import AmplitudeX
from dualtip.plugins.sim.tapping import AmplitudeCurve
from dualtip.supervisor.tick.signals import Signals


class Params:
    alpha_a, k_x, A_CP = 3e6, 10e6, 0.1e-6


A0 = 0.4e-6


def signals(amplitude, x=0.0, approach=1.0):
    return Signals(amplitude=amplitude, free_amplitude=A0, tip_x=x, approach=approach)


@pytest.mark.parametrize("approach", [1.0, -1.0], ids=["tipI", "tipII"])
def test_null_far_from_the_object(approach):
    assert AmplitudeX(Params, "x")(signals(A0, approach=approach), 1e-3) == 0.0


@pytest.mark.parametrize(("approach", "sign"), [(1.0, -1.0), (-1.0, 1.0)], ids=["tipI", "tipII"])
def test_grows_on_approach_and_pushes_against_the_approach(approach, sign):
    coupling = AmplitudeX(Params, "x")
    forces = [coupling(signals(a, approach=approach), 1e-3) for a in (0.35e-6, 0.25e-6, 0.15e-6)]
    assert all(sign * f > 0 for f in forces)
    assert abs(forces[0]) < abs(forces[1]) < abs(forces[2])
    assert forces[1] == pytest.approx(sign * 3e6 * 0.15e-6)


@pytest.mark.parametrize("approach", [1.0, -1.0], ids=["tipI", "tipII"])
def test_adds_the_contact_spring_after_x_cp(approach):
    coupling = AmplitudeX(Params, "x")
    coupling(signals(0.1e-6, x=1e-6, approach=approach), 1e-3)  # latches x_CP = 1 µm
    pressed = coupling(signals(0.09e-6, x=1e-6 + approach * 20e-9, approach=approach), 1e-3)
    amplitude_only = -approach * 3e6 * (A0 - 0.09e-6)
    assert pressed == pytest.approx(amplitude_only - approach * 10e6 * 20e-9)
    assert abs(pressed) > abs(amplitude_only)


def test_spring_only_while_at_full_contact_and_reset_forgets_x_cp():
    coupling = AmplitudeX(Params, "x")
    coupling(signals(0.1e-6, x=0.0), 1e-3)
    retreated = coupling(signals(0.2e-6, x=-0.5e-6), 1e-3)
    assert retreated == pytest.approx(-3e6 * 0.2e-6)
    coupling.reset()
    relatched = coupling(signals(0.1e-6, x=2e-6), 1e-3)
    assert relatched == pytest.approx(-3e6 * 0.3e-6)


def test_no_force_without_a_free_amplitude():
    sig = Signals(amplitude=0.1e-6)
    assert AmplitudeX(Params, "x")(sig, 1e-3) == 0.0


NOISE = 2e-9
"""m rms: the simulated amplitude noise per sample (config/sim.yaml)."""


def test_grazing_a_cp_in_free_air_does_not_latch_x_cp():
    """Issue 14 (2): an amplitude 2σ above ``A_CP`` for 3 s (its samples dip below ``A_CP``
    one tick in 40) neither latches ``x_CP`` nor ever adds the contact spring."""
    rng = np.random.default_rng(14)
    coupling = AmplitudeX(Params, "x")
    amplitudes = Params.A_CP + 2.0 * NOISE + rng.normal(0.0, NOISE, 3000)
    assert (amplitudes <= Params.A_CP).sum() > 30
    forces = [coupling(signals(a, x=i * 1e-9), 1e-3) for i, a in enumerate(amplitudes)]
    assert np.isnan(coupling.x_CP)
    assert forces == pytest.approx([-3e6 * (A0 - a) for a in amplitudes])


@pytest.mark.parametrize("seed", range(8))
def test_the_spring_engages_at_touch_on_the_simulated_curve(sim_config, seed):
    """Issue 14 (2), SPEC §4: approaching a surface at 1 µm/s through the simulator's
    amplitude curve with its noise, ``x_CP`` latches once the tip touches (gap ≤ 0), and
    within 15 nm of pressing."""
    curve = AmplitudeCurve(sim_config.tapping)
    assert curve(0.0) == pytest.approx(Params.A_CP, abs=1e-12)
    rng = np.random.default_rng(seed)
    coupling = AmplitudeX(Params, "x")
    gap = 200e-9
    while np.isnan(coupling.x_CP):
        gap -= 1e-9
        coupling(signals(curve(gap) + rng.normal(0.0, NOISE), x=200e-9 - gap), 1e-3)
    assert -15e-9 <= gap <= 0.0
