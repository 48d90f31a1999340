"""Eq. 4: the virtual guide on y (plugins/couplings/grasp_line_y.py)."""

import math

import numpy as np
import pytest
from dualtip.plugins.couplings.grasp_line_y import GraspLineY
from dualtip.supervisor.tick.signals import Signals


class Params:
    k_y = 10e6


def test_absent_before_the_guide_exists():
    sig = Signals(tip_y=1e-6, grasp_line=math.nan)
    assert GraspLineY(Params, "y")(sig, 1e-3) == 0.0


@pytest.mark.parametrize("offset", [50e-9, -50e-9], ids=["above", "below"])
def test_restoring_towards_the_grasp_line(offset):
    guide = GraspLineY(Params, "y")
    sig = Signals(tip_y=0.3e-6 + offset, grasp_line=0.3e-6)
    forces = [guide(sig, 1e-3) for _ in range(100)]
    assert forces[-1] == pytest.approx(-10e6 * offset)
    assert forces[-1] * offset < 0


@pytest.mark.parametrize("offset", [1.9e-6, -1.9e-6], ids=["above", "below"])
def test_engages_from_far_off_the_line_at_a_bounded_rate(offset):
    """Issue 14 (4): appearing 1.9 µm off the line, the guide starts at no force and its
    force on a handle held still grows by at most 10 N/s (3 N takes 0.3 s), always
    restoring, until it is Eq. 4's full spring."""
    guide = GraspLineY(Params, "y")
    sig = Signals(tip_y=offset, grasp_line=0.0)
    forces = np.array([guide(sig, 1e-3) for _ in range(2500)])
    assert abs(forces[0]) <= 10.0 * 1e-3 + 1e-12
    assert np.abs(np.diff(forces)).max() <= 10.0 * 1e-3 + 1e-12
    assert np.all(forces * offset <= 0.0)
    assert np.abs(forces[:299]).max() < 3.0
    assert forces[-1] == pytest.approx(-10e6 * offset)


def test_null_on_the_grasp_line():
    assert GraspLineY(Params, "y")(Signals(tip_y=0.2e-6, grasp_line=0.2e-6), 1e-3) == 0.0


def test_the_anchor_steps_as_the_min_max_form_bit_for_bit():
    """The anchor's clamp is written out in comparisons (a tick's ``min``/``max`` calls
    saved): the force and the anchor are those of ``min(max(y0, a − step), a + step)`` to
    the bit, with the line inside the step, beyond it either way, and at ±0."""
    dt = 0.25e-3
    step = 10.0 * dt / Params.k_y
    rng = np.random.default_rng(5)
    cases = 0
    for anchor in (0.0, -0.0, 0.3e-6, -1.7e-6):
        for line in (anchor, -anchor, anchor + 0.4 * step, anchor - step, anchor + step,
                     anchor + 3.0 * step, anchor - 1e-6, 0.0, -0.0):
            y = anchor + float(rng.normal(0.0, 50e-9))
            guide = GraspLineY(Params, "y")
            guide._anchor = anchor
            force = guide(Signals(tip_y=y, grasp_line=line), dt)
            expected_anchor = min(max(line, anchor - step), anchor + step)
            assert guide._anchor.hex() == expected_anchor.hex()
            assert force.hex() == (-Params.k_y * (y - expected_anchor)).hex()
            cases += 1
    assert cases == 36
