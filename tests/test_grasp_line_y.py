"""Eq. 4: the virtual guide on y (plugins/couplings/grasp_line_y.py)."""

import math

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
    sig = Signals(tip_y=0.3e-6 + offset, grasp_line=0.3e-6)
    force = GraspLineY(Params, "y")(sig, 1e-3)
    assert force == pytest.approx(-10e6 * offset)
    assert force * offset < 0


def test_null_on_the_grasp_line():
    assert GraspLineY(Params, "y")(Signals(tip_y=0.2e-6, grasp_line=0.2e-6), 1e-3) == 0.0
