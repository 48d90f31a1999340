"""Plugins: built-ins and third parties register through the `dualtip` entry-point group."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.registry import PluginError, build_registry

ROOT = Path(__file__).resolve().parent.parent

PLUGIN = '''
from dualtip.supervisor.hookspecs import hookimpl

class Stiff:
    def __init__(self, params, axis):
        self.axis = axis
    def __call__(self, signals, dt):
        return -1.0
    def reset(self):
        pass

@hookimpl
def dualtip_couplings():
    return {NAME: Stiff}
'''


def write_plugin(directory: Path, module: str, coupling: str) -> None:
    (directory / f"{module}.py").write_text(PLUGIN.replace("NAME", repr(coupling)))


def test_builtins_arrive_through_entry_points():
    registry = build_registry()
    assert registry.provided["rig_adapters"]["sim"].source == "sim"
    assert registry.provided["couplings"]["null"].source == "couplings"


def test_a_third_party_entry_point_is_found(tmp_path, monkeypatch):
    write_plugin(tmp_path, "dualtip_stiff", "stiff_x")
    info = tmp_path / "dualtip_stiff-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: dualtip-stiff\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[dualtip]\nstiff = dualtip_stiff\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry = build_registry()
    assert registry.provided["couplings"]["stiff_x"].source == "stiff"
    assert registry.get("couplings", "stiff_x")(None, "x")(None, 1e-3) == -1.0


def test_a_plugin_module_given_by_name_is_loaded(tmp_path, monkeypatch):
    write_plugin(tmp_path, "my_lab_plugin", "lab_x")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry = build_registry(["my_lab_plugin"])
    assert registry.provided["couplings"]["lab_x"].source == "my_lab_plugin"


def test_an_unknown_name_lists_what_is_available():
    registry = build_registry()
    with pytest.raises(PluginError, match=r"unknown rig adapter 'robot'; available: .*sim"):
        registry.get("rig_adapters", "robot")


def test_a_name_provided_twice_is_an_error(tmp_path, monkeypatch):
    write_plugin(tmp_path, "twin_one", "twin_x")
    write_plugin(tmp_path, "twin_two", "twin_x")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(PluginError, match="provided twice"):
        build_registry(["twin_one", "twin_two"])


@pytest.mark.parametrize("args,message", [
    (["--plugin", "no_such_module_xyz"], "cannot load plugin module 'no_such_module_xyz'"),
    (["--rig", "robot"], "unknown rig adapter 'robot'"),
], ids=["plugin", "rig"])
def test_cli_reports_plugin_errors_with_status_2(capsys, args, message):
    status = main(["run", str(ROOT / "protocols" / "pick_place.yaml"), *args])
    err = capsys.readouterr().err
    assert status == 2
    assert message in err
    assert "Traceback" not in err


def test_imported_packages_are_this_projects():
    import dualtip.plugins
    import dualtip.supervisor

    for package, folder in ((dualtip.supervisor, "supervisor"), (dualtip.plugins, "plugins")):
        paths = [Path(p).resolve() for p in package.__path__]
        assert paths[0] == ROOT / folder, textwrap.shorten(
            f"{package.__name__} imported from {paths}", 200)


OBSERVER = '''
from dualtip.supervisor.hookspecs import hookimpl

SEEN = []

@hookimpl
def dualtip_run_started(protocol, config):
    SEEN.append(("started", protocol.name, config.rate))

@hookimpl
def dualtip_state_entered(state, event, t):
    SEEN.append(("entered", state, event))

@hookimpl
def dualtip_run_finished(summary):
    SEEN.append(("finished", summary["final_state"], summary["ok"]))
'''


def test_an_observer_plugin_sees_the_run_start_every_phase_and_the_end(tmp_path, monkeypatch,
                                                                        capsys):
    (tmp_path / "lab_observer.py").write_text(OBSERVER)
    monkeypatch.syspath_prepend(str(tmp_path))
    status = main(["run", str(ROOT / "protocols" / "pick_place.yaml"), "--plugin",
                   "lab_observer", "--max-time", "1"])
    capsys.readouterr()
    import lab_observer

    seen = lab_observer.SEEN
    assert status == 1
    assert seen[0] == ("started", "pick and place one sphere", 1000.0)
    assert seen[1] == ("entered", "task1.coarse.place", "start")
    assert ("entered", "task1.coarse.level", "confirm") in seen
    assert seen[-1] == ("finished", seen[-2][1], False)
