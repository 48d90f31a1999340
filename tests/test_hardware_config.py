"""rig.yaml's ``hardware:`` section: absent by default, the example in docs/hardware.md
valid, mistakes refused with what is wrong."""

from __future__ import annotations

import re
from pathlib import Path
from typing import get_args

import pytest
import yaml
from dualtip.supervisor.inputs.hardware import Hardware, Role
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.rig import ROLES
from pydantic import ValidationError

ROOT = Path(__file__).resolve().parents[1]


def docs_example() -> dict:
    text = (ROOT / "docs" / "hardware.md").read_text()
    block = re.search(r"```yaml\n(hardware:\n.*?)```", text, re.S).group(1)
    return yaml.safe_load(block)["hardware"]


def test_the_shipped_rig_has_no_hardware_section_so_runs_are_unchanged(rig_config):
    assert rig_config.hardware is None
    dumped = rig_config.model_dump(mode="json")
    dumped.pop("hardware")
    assert RigConfig.model_validate(dumped) == rig_config


def test_the_roles_are_the_rigs_roles():
    assert get_args(Role) == ROLES


def test_the_example_in_the_docs_is_valid_and_in_si():
    hardware = Hardware.model_validate(docs_example())
    assert hardware.roles["motorized"] == "pi" and hardware.omega.force_ramp == 0.5
    nanostage = hardware.pi.nanostage
    assert nanostage.connection.kind == "tcpip" and nanostage.unit == pytest.approx(1e-6)
    assert nanostage.velocity == pytest.approx(1e-4)
    assert hardware.pi.motorized.velocity == pytest.approx(0.025)
    assert hardware.daq.piezotube.gain == pytest.approx((1e-6, 1e-6, 1e-6))
    assert hardware.daq.photodiodes["II"].amplitude == "Dev1/ai7"


@pytest.mark.parametrize(("change", "message"), [
    ({"roles": {"hands": "omega"}}, "Input should be 'haptic', 'photodiodes'"),
    ({"omega": {"axes": ["x", "x", "z"]}}, "axes must name x, y and z once each"),
    ({"omega": {"directions": [1, 0, 1]}}, "Input should be 1 or -1"),
    ({"pi": {}}, "name the nanostage's or the motorized stage's controller"),
    ({"pi": {"nanostage": {"connection": {"kind": "gpib"}}}},
     "does not match any of the expected tags: 'tcpip'"),
    ({"daq": {"photodiodes": {"I": docs_example()["daq"]["photodiodes"]["I"]}}},
     "photodiodes needs both I and II"),
    ({"daq": {"piezotube": {"channels": ["a", "b", "c"], "gain": [-1e-6, 1e-6, 1e-6]}}},
     "gain must be positive"),
    ({"daq": {"piezotube": {"channels": ["a", "b", "c"], "gain": [1e-6] * 3,
                            "offset": [11, 0, 0]}}}, "offset must lie within output_range"),
    ({"omega": {"force_ramp": "3 m"}}, "is not in a unit of s"),
], ids=["role", "axes", "direction", "pi-empty", "connection", "one-diode", "gain", "offset",
        "unit"])
def test_mistakes_are_refused_with_what_is_wrong(change, message):
    with pytest.raises(ValidationError, match=re.escape(message)):
        Hardware.model_validate({"roles": {"haptic": "omega"}, **change})
