"""``dualtip check``, and the command line on hardware adapters whose vendor library is
missing: one clear line, exit 2, never a traceback; ``dualtip plugins`` listing them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from dualtip.supervisor.cli.main import main
from hardware_fakes import (
    DIODE_CHANNELS,
    NANOSTAGE_PI,
    TUBE_CHANNELS,
    FakeOmega,
    absent_modules,
    install,
    omega_modules,
)

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = str(ROOT / "protocols" / "pick_place.yaml")
VENDOR = ("forcedimension_core", "forcedimension_core.dhd", "pipython", "nidaqmx")
MIRRORED = '''
from dualtip.plugins.sim.setup import make_setup
from dualtip.supervisor.hookspecs import hookimpl


def mirrored(rig, request):
    """The simulated rig with its nanostage readback mirrored in x (a wiring mistake)."""
    setup, evaluator = make_setup(rig, request)
    read = setup.rig.read

    def mirrored_read():
        reading = read()
        reading.nanostage[0] = -reading.nanostage[0]
        return reading

    setup.rig.read = mirrored_read
    return setup, evaluator


@hookimpl
def dualtip_rig_adapters():
    return {"mirrored": mirrored}
'''


@pytest.fixture
def no_vendor_libraries(monkeypatch):
    install(monkeypatch, absent_modules(*VENDOR))


@pytest.fixture
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err.strip()


@pytest.mark.parametrize("rig", ["sim", "null"])
def test_check_passes_on_the_built_in_rigs(capsys, at_root, rig):
    assert main(["check", "--rig", rig]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["check", "result", "detail"]
    assert [line.split()[0] for line in out[1:-1]] == [
        "capabilities", "reads", "move", "move", "move", "zero", "spring", "stop", "limits"]
    assert out[-1] == f"rig adapter {rig!r}: every check passed"


def test_check_takes_the_rig_from_a_protocol_and_prints_json(capsys, tmp_path):
    assert main(["check", "--protocol", PROTOCOL, "--rig", "sim", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {row["check"]: row["result"] for row in rows}["move nanostage"] == "pass"


def test_a_failing_check_exits_1_and_says_which(capsys, at_root, tmp_path, monkeypatch):
    (tmp_path / "mirrored_rig.py").write_text(MIRRORED)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["check", "--rig", "mirrored", "--plugin", "mirrored_rig", "--json"]) == 1
    results = {row["check"]: row["result"] for row in json.loads(capsys.readouterr().out)}
    assert results["move nanostage"] == "FAIL" and results["move motorized"] == "pass"


def test_check_without_a_rig_configuration_is_bad_input(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["check", "--rig", "null"]) == 2
    assert error_line(capsys) == ("dualtip: error: config/rig.yaml: --config: no such file "
                                  "(give --config RIG.yaml or --protocol PROTOCOL)")


@pytest.mark.parametrize("command", [["run", PROTOCOL], ["check", "--protocol", PROTOCOL]],
                         ids=["run", "check"])
def test_the_real_handle_without_its_sdk_is_one_line_exit_2(capsys, no_vendor_libraries,
                                                             command):
    assert main([*command, "--rig", "omega+sim"]) == 2
    line = error_line(capsys)
    assert line.startswith("dualtip: error: the Force Dimension SDK library was not found: ")
    assert "pip install 'dualtip[omega]'" in line


def test_a_device_adapter_alone_is_one_line_exit_2(capsys, monkeypatch):
    install(monkeypatch, omega_modules(FakeOmega()))
    assert main(["run", PROTOCOL, "--rig", "omega"]) == 2
    assert "'omega' serves haptic only" in error_line(capsys)


@pytest.fixture
def hardware_yaml(tmp_path) -> Path:
    data = yaml.safe_load((ROOT / "config" / "rig.yaml").read_text())
    data["hardware"] = {
        "roles": {"haptic": "omega", "nanostage": "pi", "photodiodes": "daq",
                  "piezotube": "daq", "motorized": "sim", "console": "sim", "clock": "sim"},
        "pi": {"nanostage": NANOSTAGE_PI},
        "daq": {"photodiodes": DIODE_CHANNELS, "piezotube": TUBE_CHANNELS},
    }
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_validate_checks_the_hardware_section_without_opening_anything(capsys, hardware_yaml,
                                                                        no_vendor_libraries):
    assert main(["validate", PROTOCOL, "--config", str(hardware_yaml), "--rig", "rig"]) == 0
    assert "rig adapter 'rig'" in capsys.readouterr().out


def test_a_run_on_the_hardware_section_without_the_libraries_is_one_line(capsys, hardware_yaml,
                                                                         no_vendor_libraries):
    assert main(["run", PROTOCOL, "--config", str(hardware_yaml), "--rig", "rig"]) == 2
    assert "the Force Dimension SDK library was not found" in error_line(capsys)


def test_an_unknown_key_in_the_hardware_section_names_its_line(capsys, hardware_yaml):
    text = hardware_yaml.read_text().replace("  roles:", "  rolls: {}\n  roles:")
    hardware_yaml.write_text(text)
    assert main(["validate", PROTOCOL, "--config", str(hardware_yaml)]) == 2
    line = error_line(capsys)
    number = text.splitlines().index("  rolls: {}") + 1
    assert line == f"dualtip: error: {hardware_yaml}:{number}: hardware.rolls: unknown key"


def test_plugins_lists_the_hardware_adapters_with_their_extra_and_library(capsys, monkeypatch,
                                                                          no_vendor_libraries):
    install(monkeypatch, omega_modules(FakeOmega()))
    assert main(["plugins", "--json"]) == 0
    rows = {row["name"]: row for row in json.loads(capsys.readouterr().out)
            if row["kind"] == "rig_adapters"}
    assert {name: (rows[name]["extra"], rows[name]["library"]) for name in
            ("omega", "pi", "daq", "sim")} == {
        "omega": ("omega", "forcedimension_core present"),
        "pi": ("pi", "pipython missing"), "daq": ("daq", "nidaqmx missing"), "sim": ("", "")}
    assert {"rig", "terminal"} <= set(rows)
    assert rows["omega"]["module"] == "dualtip.plugins.omega"
