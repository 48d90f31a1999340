"""Blocking a plugin by name: ``--disable-plugin NAME`` on every command that loads plugins
and ``plugins: {disable: [...]}`` in a protocol; ``dualtip plugins`` lists every kind."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pytest
import yaml
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.registry import Registry

ROOT = Path(__file__).resolve().parents[1]
PICK_PLACE = ROOT / "protocols" / "pick_place.yaml"
COLUMNS = {"kind", "name", "plugin", "module", "distribution"}
BUILTIN = {"couplings": "couplings", "detectors": "detectors", "automations": "automations",
           "phase_groups": "phases", "rig_adapters": "sim", "estimators": "estimators"}
"""Each kind and one built-in plugin that provides it."""


def listed(capsys, *args: str) -> list[dict]:
    assert main(["plugins", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def line_of(path: Path, text: str) -> int:
    return next(n for n, line in enumerate(path.read_text().splitlines(), 1) if text in line)


def protocol(tmp_path: Path, plugins) -> Path:
    """``pick_place.yaml`` with its ``plugins`` block replaced (paths made absolute)."""
    document = yaml.safe_load(PICK_PLACE.read_text())
    document.update(rig=str(ROOT / "config" / "rig.yaml"), sim=str(ROOT / "config" / "sim.yaml"),
                    plugins=plugins)
    path = tmp_path / "protocol.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def test_plugins_lists_the_six_kinds_each_row_with_its_source(capsys):
    rows = listed(capsys)
    assert Registry.KINDS == ("couplings", "detectors", "automations", "phase_groups",
                              "rig_adapters", "estimators")
    assert {row["kind"] for row in rows} == set(Registry.KINDS)
    assert all(set(row) >= COLUMNS for row in rows)
    for kind, plugin in BUILTIN.items():
        mine = [row for row in rows if row["kind"] == kind and row["plugin"] == plugin]
        assert mine, kind
        assert all(row["module"] == f"dualtip.plugins.{plugin}" for row in mine)
        assert all(row["distribution"].split()[0] == "dualtip" for row in mine)
    names = {(row["kind"], row["name"]) for row in rows}
    assert {("detectors", "surface"), ("automations", "lower"), ("phase_groups", "alignI"),
            ("estimators", "algebraic"), ("rig_adapters", "replay")} <= names


@pytest.mark.parametrize("name", ["detectors", "phases", "sim", "couplings"])
def test_disable_plugin_removes_exactly_that_plugins_rows(capsys, name):
    every = listed(capsys)
    left = listed(capsys, "--disable-plugin", name)
    assert any(row["plugin"] == name for row in every)
    assert left == [row for row in every if row["plugin"] != name]


REPLACEMENT = '''
from dualtip.plugins.sim.setup import make_setup
from dualtip.supervisor.hookspecs import hookimpl

@hookimpl
def dualtip_rig_adapters():
    return {"sim": make_setup}
'''


def test_a_disabled_builtin_may_be_provided_by_another_plugin(capsys, tmp_path, monkeypatch):
    (tmp_path / "lab_sim.py").write_text(REPLACEMENT)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["plugins", "--plugin", "lab_sim"]) == 2  # the built-in is not disabled
    assert "rig adapter 'sim' is provided twice" in capsys.readouterr().err
    sim = [row for row in listed(capsys, "--plugin", "lab_sim", "--disable-plugin", "sim")
           if row["kind"] == "rig_adapters" and row["name"] == "sim"]
    assert sim == [{"kind": "rig_adapters", "name": "sim", "plugin": "lab_sim",
                    "module": "lab_sim", "distribution": "--plugin", "extra": "", "library": ""}]


@pytest.mark.parametrize("command", ["plugins", "validate", "run", "step", "graph"])
def test_disabling_an_unknown_plugin_is_one_clear_line(capsys, monkeypatch, command):
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    args = [] if command == "plugins" else [str(PICK_PLACE)]
    assert main([command, *args, "--disable-plugin", "no_such_plugin"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("dualtip: error: cannot disable plugin 'no_such_plugin': no such "
                          "plugin; known: automations, composite, couplings, daq, detectors, "
                          "estimators")


@pytest.mark.parametrize("command", ["validate", "run"])
def test_a_protocols_disable_list_blocks_the_plugin(capsys, tmp_path, command):
    path = protocol(tmp_path, {"disable": ["detectors"]})
    assert main([command, str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    line = line_of(path, "kind: pick_place")
    assert (f"{path}:{line}: tasks.0.kind: leaf coarse.lowerII uses detector 'surface', which "
            "no plugin provides (is its plugin disabled?); available: none") in err


def test_a_protocol_may_disable_what_it_does_not_use(capsys, tmp_path):
    path = protocol(tmp_path, {"disable": ["replay", "null"]})
    assert main(["validate", str(path)]) == 0
    capsys.readouterr()
    assert main(["validate", str(path), "--rig", "replay:run.h5"]) == 2
    err = capsys.readouterr().err
    assert "unknown rig adapter 'replay'; available: " in err
    assert "replay" not in err.split("available: ")[1] and "sim" in err.split("available: ")[1]


def test_an_unknown_name_in_a_protocols_disable_list_is_located(capsys, tmp_path):
    path = protocol(tmp_path, {"load": [], "disable": ["sim", "simulator"]})
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    line = line_of(path, "simulator")
    assert err.startswith(f"dualtip: error: {path}:{line}: plugins.disable.1: cannot disable "
                          "plugin 'simulator': no such plugin")
