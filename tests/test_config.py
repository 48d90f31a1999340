"""Configuration errors name the file, the line and the key; the CLI exits 2 without a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.inputs.yaml_lines import InputError, InputErrors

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


def test_every_error_of_a_config_file_is_reported(tmp_path):
    text = RIG.replace("  A_CP: 0.1 um", "  A_CP: 0.1 s").replace("  points: 12",
                                                                   "  points: twelve")
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    with pytest.raises(InputErrors) as raised:
        load_model(RigConfig, path)
    assert [(e.key, e.line) for e in raised.value.errors] == [
        ("couplings.A_CP", line_of(text, "A_CP")), ("guide.points", line_of(text, "points:"))]


@pytest.mark.parametrize(("section", "key", "value"), [
    ("safety", "max_tip_force", "5 uN"), ("safety", "stale_after", "10 ms"),
    ("safety", "fault_ramp", "200 ms"), ("safety", "max_overruns", 2),
    ("safety", "amplitude_excess", "20 nm"), ("haptic", "force_limit", "1 N"),
], ids=lambda v: str(v))
def test_an_override_may_tighten_a_safety_limit(tmp_path, section, key, value):
    path = tmp_path / "rig.yaml"
    path.write_text(RIG)
    rig = load_model(RigConfig, path, {section: {key: value}})
    assert getattr(getattr(rig, section), key) != getattr(
        getattr(load_model(RigConfig, path), section), key)


@pytest.mark.parametrize(("overrides", "key"), [
    ({"safety": {"max_tip_force": "11 uN"}}, "safety.max_tip_force"),
    ({"safety": {"max_overruns": 6}}, "safety.max_overruns"),
    ({"safety": {"fault_ramp": "49 ms"}}, "safety.fault_ramp"),
    ({"safety": {"fault_ramp": "2 s"}}, "safety.fault_ramp"),
    ({"stages": {"piezotube": {"max_step": "51 nm"}}}, "stages.piezotube.max_step"),
    ({"stages": {"motorized": {"travel": ["25 mm", "25 mm", "26 mm"]}}},
     "stages.motorized.travel.2"),
], ids=lambda v: v if isinstance(v, str) else "")
def test_an_override_never_loosens_a_safety_limit(tmp_path, overrides, key):
    path = tmp_path / "rig.yaml"
    path.write_text(RIG)
    with pytest.raises(InputError) as raised:
        load_model(RigConfig, path, overrides)
    assert raised.value.key == key


def test_non_finite_values_are_refused_everywhere(tmp_path):
    path = tmp_path / "rig.yaml"
    path.write_text(RIG.replace("window: [0.15, 0.70]", "window: [.nan, 0.70]"))
    with pytest.raises(InputError) as raised:
        load_model(RigConfig, path)
    assert (raised.value.key, raised.value.message) == ("guide.window.0",
                                                        "Input should be a finite number")
