"""Safety clamps: haptic force and stage set-points stay inside their limits."""

from __future__ import annotations

import math

import pytest

from supervisor.context import Command
from supervisor.safety import HARD_FORCE_LIMIT, Safety


def last_setpoints():
    return {name: [0.0, 0.0, 0.0] for name in ("motorized", "piezotube", "nanostage")}


@pytest.mark.parametrize("force,expected", [(5.0, 3.0), (-7.0, -3.0), (math.inf, 3.0),
                                            (math.nan, 0.0), (2.5, 2.5)],
                         ids=["over", "under", "inf", "nan", "within"])
def test_haptic_force_is_clamped_per_axis(rig_config, force, expected):
    safety = Safety(rig_config)
    cmd = Command(force=[force, 0.0, -force if math.isfinite(force) else 0.0])
    safety.apply(cmd, last_setpoints())
    assert cmd.force[0] == expected
    assert abs(cmd.force[2]) <= HARD_FORCE_LIMIT


def test_a_configured_limit_above_3_n_is_refused(rig_config):
    with pytest.raises(ValueError, match="less than or equal to 3"):
        rig_config.safety.model_validate({**rig_config.safety.model_dump(), "force_limit": 4.0})


def test_set_point_outside_travel_is_clamped_and_reported(rig_config):
    safety = Safety(rig_config)
    last = last_setpoints()
    last["nanostage"] = [24.99e-6, 0.0, 0.0]
    cmd = Command(actuator="nanostage", setpoint=[30e-6, 0.0, 0.0])
    safety.apply(cmd, last)
    assert cmd.setpoint[0] == pytest.approx(25e-6)
    assert "outside travel ±25 µm" in safety.reports["nanostage_travel"]
    assert safety.clamps["nanostage_travel"] == 1


def test_set_point_step_is_limited_per_tick(rig_config):
    safety = Safety(rig_config)
    cmd = Command(actuator="piezotube", setpoint=[0.0, 1e-6, 0.0])
    safety.apply(cmd, last_setpoints())
    assert cmd.setpoint[1] == pytest.approx(rig_config.stages.piezotube.max_step)
    assert "per tick" in safety.reports["piezotube_step"]
