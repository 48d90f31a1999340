"""Eq. 9: F_hz = α_f (F_ao − F0) — the sign of the feedback in each situation of Table IV."""

from __future__ import annotations

import math

import pytest
from dualtip.plugins.couplings.feel_z import FeelZ
from dualtip.supervisor.tick.signals import Signals
from pickplace_fixtures import configs

F0 = -1.0e-6


@pytest.fixture
def feel():
    rig, _ = configs()
    return FeelZ(rig.couplings, "z")


@pytest.mark.parametrize(("force", "sign"), [
    pytest.param(F0, 0, id="grip-only-null"),
    pytest.param(F0 - 0.5e-6, -1, id="adhesion-attractive"),
    pytest.param(F0 - 0.2e-6, -1, id="residual-attractive"),
    pytest.param(0.0, 1, id="lost-positive"),
])
def test_sign(feel, force, sign):
    value = feel(Signals(force=force, grip_offset=F0), 1e-3)
    assert math.copysign(1, value) == sign if sign else value == 0.0


def test_scale_is_alpha_f(feel):
    value = feel(Signals(force=F0 - 1e-6, grip_offset=F0), 1e-3)
    assert value == pytest.approx(-2.0)


def test_null_before_grasp(feel):
    assert feel(Signals(force=-1e-6), 1e-3) == 0.0
    assert "alpha_f=2e+06" in repr(feel)
