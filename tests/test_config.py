"""Configuration errors name the file, the line and the key; the CLI exits 2 without a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.inputs.yaml_lines import InputError

ROOT = Path(__file__).resolve().parent.parent
RIG = (ROOT / "config" / "rig.yaml").read_text()


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


CASES = {
    "unknown-key": ("  k_z: 1e6 N/m", "  k_z: 1e6 N/m\n  k_w: 3", "couplings.k_w", "unknown key",
                    "k_w: 3"),
    "missing-key": ("  k_y: 10e6 N/m\n", "", "couplings.k_y", "required key is missing",
                    "couplings:"),
    "wrong-unit": ("  A_CP: 0.1 um", "  A_CP: 0.1 s", "couplings.A_CP", "not in a unit of m",
                   "A_CP: 0.1 s"),
    "out-of-range": ("  force_limit: 3 N\n  stale", "  force_limit: 5 N\n  stale",
                     "safety.force_limit", "less than or equal to 3", "force_limit: 5 N"),
    "not-a-number": ("  points: 12", "  points: twelve", "guide.points", "valid integer",
                     "points: twelve"),
}


@pytest.mark.parametrize("case", CASES.values(), ids=CASES.keys())
def test_config_error_names_file_line_and_key(tmp_path, case):
    old, new, key, message, at = case
    text = RIG.replace(old, new, 1)
    assert text != RIG
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as raised:
        load_model(RigConfig, path)
    error = raised.value
    assert error.key == key
    assert message in error.message
    assert error.line == line_of(text, at)
    assert str(path) in str(error)


def test_bad_config_exits_2_without_traceback(tmp_path, capsys):
    path = tmp_path / "rig.yaml"
    path.write_text(RIG.replace("  A_CP: 0.1 um", "  A_CP: 0.1 s"))
    status = main(["run", str(ROOT / "protocols" / "pick_place.yaml"), "--config", str(path)])
    err = capsys.readouterr().err
    assert status == 2
    assert f"{path}:{line_of(path.read_text(), 'A_CP')}: couplings.A_CP" in err
    assert "Traceback" not in err


def test_invalid_yaml_names_the_line(tmp_path):
    path = tmp_path / "rig.yaml"
    path.write_text("rate: 1 kHz\nstages: [\n")
    with pytest.raises(InputError, match=r"rig\.yaml:\d+: invalid YAML"):
        load_model(RigConfig, path)


@pytest.mark.parametrize("text,value", [("2.8 N/m", 2.8), ("2800 mN/m", 2.8), (2.8, 2.8)],
                         ids=["N/m", "mN/m", "number"])
def test_units_are_parsed_to_si(tmp_path, text, value):
    path = tmp_path / "rig.yaml"
    path.write_text(RIG.replace("k_n: 2.8 N/m", f"k_n: {text}"))
    assert load_model(RigConfig, path).cantilevers.I.k_n == pytest.approx(value)
