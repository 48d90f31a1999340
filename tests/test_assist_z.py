"""Eq. 10: repulsive help to lift, then a restoring spring above z_PO (Table III)."""

from __future__ import annotations

import pytest
from dualtip.plugins.couplings.assist_z import AssistZ
from dualtip.supervisor.tick.signals import NAN, Signals
from pickplace_fixtures import configs

F0 = -1.0e-6
Z_PO = 0.4e-6
RESIDUAL = -0.25e-6


def assist(k_z: float | None = None) -> AssistZ:
    rig, _ = configs()
    params = rig.couplings if k_z is None else rig.couplings.model_copy(update={"k_z": k_z})
    return AssistZ(params, "z")


@pytest.mark.parametrize(("force", "z", "z_po", "expected"), [
    pytest.param(F0, 0.0, NAN, 0.0, id="A-null"),
    pytest.param(F0 - 0.4e-6, 0.2e-6, NAN, 1.0, id="AB-repulsive"),
    pytest.param(F0 + RESIDUAL, Z_PO + 0.1e-6, Z_PO, 0.625 - 0.1, id="CD-spring-balancing"),
    pytest.param(F0 + RESIDUAL, Z_PO - 0.1e-6, Z_PO, 0.625, id="EF-no-spring-below"),
    pytest.param(F0, 0.1e-6, Z_PO, 0.0, id="F-null"),
])
def test_law(force, z, z_po, expected):
    sig = Signals(force=force, grip_offset=F0, tip_z=z, pull_off_height=z_po)
    assert assist()(sig, 1e-3) == pytest.approx(expected, abs=1e-9)


def test_equilibrium_height_rises_when_k_z_is_lowered():
    """z_D solves −α_f (F_ao − F0) = k_z (z_D − z_PO)."""
    heights = {}
    for k_z in (1e6, 0.5e6):
        law = assist(k_z)
        z = Z_PO + 0.625 / k_z
        sig = Signals(force=F0 + RESIDUAL, grip_offset=F0, tip_z=z, pull_off_height=Z_PO)
        assert law(sig, 1e-3) == pytest.approx(0.0, abs=1e-9)
        heights[k_z] = z
    assert heights[0.5e6] > heights[1e6]


def test_placing_needs_a_growing_push():
    """D–E: from z_D down to z_PO the repulsion grows (the operator must push)."""
    law = assist()
    forces = [law(Signals(force=F0 + RESIDUAL, grip_offset=F0, tip_z=z, pull_off_height=Z_PO),
                  1e-3) for z in (1.0e-6, 0.8e-6, 0.6e-6, 0.4e-6)]
    assert forces == sorted(forces)
    assert forces[-1] > 0.5
