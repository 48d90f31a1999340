"""The ``drifting`` estimator's priors come from rig.yaml, not from constants in the code."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from dualtip.supervisor.estimation.sphere_fit import drifting_priors
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.inputs.yaml_lines import InputErrors

ROOT = Path(__file__).resolve().parent.parent
RIG = (ROOT / "config" / "rig.yaml").read_text()


def rig_with(tmp_path, old: str, new: str) -> Path:
    text = RIG.replace(old, new, 1)
    assert text != RIG
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    return path


def test_the_priors_are_read_from_the_rig_configuration(tmp_path):
    path = rig_with(tmp_path, "    II: 20 nm ", "    II: 7 nm ")
    path.write_text(path.read_text().replace("  creep: 2 nm/s", "  creep: 3 nm/s", 1))
    config = load_model(RigConfig, path)
    assert drifting_priors(config, "II", piezotube=True) == pytest.approx(
        (7e-9, 3e-9 / math.sqrt(3.0)))
    height, creep = drifting_priors(config, "I", piezotube=False)
    assert height == pytest.approx(5e-9) and creep == 0.0


def test_a_non_positive_height_sigma_is_refused_naming_its_key(tmp_path):
    path = rig_with(tmp_path, "    II: 20 nm ", "    II: 0 nm ")
    with pytest.raises(InputErrors) as raised:
        load_model(RigConfig, path)
    assert "guide.height_sigma.II" in str(raised.value)
