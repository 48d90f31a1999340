"""Safety clamps: force within the limit, set-points within travel and step, bad values refused."""

import math
from fractions import Fraction

import numpy as np
import pytest
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.tick.context import Command
from dualtip.supervisor.tick.safety import Safety

RIG = load_model(RigConfig, "config/rig.yaml")
STEP = RIG.stages.nanostage.max_step  # 50 nm
HALF_X = RIG.stages.nanostage.travel[0] / 2  # 25 µm

FORCES = {
    "inside": (1.2, 1.2),
    "negative_zero": (-0.0, 0.0),
    "above": (7.0, 3.0),
    "below": (-1e300, -3.0),
    "nan": (math.nan, 0.0),
    "inf": (math.inf, 0.0),
    "-inf": (-math.inf, 0.0),
    "none": (None, 0.0),
    "text": ("2", 0.0),
    "complex": (1j, 0.0),
    "array": (np.array([1.0]), 0.0),
    "numpy_float": (np.float64(5.0), 3.0),
    "numpy_float32_nan": (np.float32("nan"), 0.0),
    "bool": (True, 1.0),
    "fraction": (Fraction(1, 2), 0.5),
    "unrepresentable_int": (10**400, 0.0),
}


def last(x=0.0, y=0.0, z=0.0):
    return {"nanostage": [x, y, z], "piezotube": [0.0] * 3, "motorized": [0.0] * 3}


@pytest.mark.parametrize(("value", "expected"), FORCES.values(), ids=FORCES.keys())
def test_force_is_a_finite_float_within_the_limit(value, expected):
    cmd = Command(force=[value, 0.0, 0.0])
    Safety(RIG).apply(cmd, last())
    assert type(cmd.force[0]) is float
    assert cmd.force[0] == expected


def test_a_lower_configured_limit_wins():
    rig = RIG.model_copy(update={"safety": RIG.safety.model_copy(update={"force_limit": 1.0})})
    cmd = Command(force=[2.0, -2.0, 0.5])
    Safety(rig).apply(cmd, last())
    assert cmd.force == [1.0, -1.0, 0.5]


SETPOINTS = {
    "small_step": (10e-9, 10e-9),
    "big_step": (1e-6, STEP),
    "big_step_back": (-1e-6, -STEP),
    "nan_holds": (math.nan, 0.0),
    "inf_holds": (math.inf, 0.0),
    "none_holds": (None, 0.0),
}


@pytest.mark.parametrize(("value", "expected"), SETPOINTS.values(), ids=SETPOINTS.keys())
def test_setpoint_step_is_limited(value, expected):
    cmd = Command(actuator="nanostage", setpoint=[value, 0.0, 0.0])
    Safety(RIG).apply(cmd, last())
    assert cmd.setpoint[0] == pytest.approx(expected)
    assert cmd.actuator == "nanostage"


def test_setpoint_beyond_travel_is_clamped_and_reported():
    cmd = Command(actuator="nanostage", setpoint=[HALF_X + 1e-6, 0.0, 0.0])
    safety = Safety(RIG)
    assert safety.apply(cmd, last(x=HALF_X - 10e-9))
    assert cmd.setpoint[0] == HALF_X
    assert "nanostage_travel" in safety.reports


def test_previous_outside_travel_still_gives_a_setpoint_inside():
    cmd = Command(actuator="nanostage", setpoint=[HALF_X + 2e-6, 0.0, 0.0])
    Safety(RIG).apply(cmd, last(x=HALF_X + 1e-6))
    assert cmd.setpoint[0] == HALF_X


@pytest.mark.parametrize("actuator", ["manual", "warp_drive", 3], ids=["manual", "unknown", "int"])
def test_unknown_actuator_is_refused(actuator):
    cmd = Command(actuator=actuator, setpoint=[1.0, 1.0, 1.0])
    safety = Safety(RIG)
    assert not safety.apply(cmd, last())
    assert cmd.actuator is None
    assert "unknown_actuator" in safety.reports


def test_move_from_an_unknown_last_setpoint_is_refused():
    cmd = Command(actuator="nanostage", setpoint=[0.0, 0.0, 0.0])
    Safety(RIG).apply(cmd, last(x=math.nan))
    assert cmd.actuator is None


def test_a_configured_limit_above_3_n_is_refused(rig_config):
    with pytest.raises(ValueError, match="less than or equal to 3"):
        rig_config.safety.model_validate({**rig_config.safety.model_dump(), "force_limit": 4.0})


def test_the_travel_report_names_the_stage_axis_and_limit(rig_config):
    safety = Safety(rig_config)
    last = {name: [0.0, 0.0, 0.0] for name in ("motorized", "piezotube", "nanostage")}
    last["nanostage"] = [24.99e-6, 0.0, 0.0]
    cmd = Command(actuator="nanostage", setpoint=[30e-6, 0.0, 0.0])
    safety.apply(cmd, last)
    assert cmd.setpoint[0] == pytest.approx(25e-6)
    assert "nanostage x set-point 30.000 µm outside travel ±25 µm" in safety.reports[
        "nanostage_travel"]
