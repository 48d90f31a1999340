"""Plugins checked when loaded (``dualtip.supervisor.registry``,
``dualtip.supervisor.plugin_checks``): every mistake a plugin module can make at load time is
one error naming the plugin, the hook and the plugin's file and line, at ``validate`` time
and before ``run`` ticks."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.registry import PluginError, build_registry

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"
HEADER = "from dualtip.supervisor.hookspecs import hookimpl\n"


def plugin(tmp_path: Path, body: str, name: str = "lab_plugin") -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text(HEADER + textwrap.dedent(body))
    return path


def validate(capsys, *args: str) -> tuple[int, list[str]]:
    status = main(["validate", str(PROTOCOL), *args])
    return status, capsys.readouterr().err.splitlines()


def coupling(call: str = "return 0.0", init: str = "pass", extra: str = "") -> str:
    return f"""
        class Law:
            def __init__(self, params, axis):
                {init}
            def __call__(self, signals, dt):
                {call}
            def reset(self):
                pass
            {extra}

        @hookimpl
        def dualtip_couplings():
            return {{"law": Law}}
        """


def line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


@pytest.mark.parametrize(("body", "needle", "message"), [
    ("@hookimpl\ndef dualtip_couplings():\n    return [1, 2]\n", "@hookimpl",
     "dualtip_couplings returned a list, not a mapping of names to factories"),
    ("@hookimpl\ndef dualtip_couplings():\n    return {'law': 5}\n", "@hookimpl",
     "dualtip_couplings gave 'law' a int, not a factory (a callable)"),
    ("@hookimpl\ndef dualtip_couplings():\n    return {3: print}\n", "@hookimpl",
     "dualtip_couplings gave the name 3: names are non-empty texts"),
    ("@hookimpl\ndef dualtip_coupling():\n    return {}\n", "@hookimpl",
     "dualtip_coupling is no dualtip hook; did you mean dualtip_couplings?"),
    ("@hookimpl\ndef dualtip_state_enter(state):\n    pass\n", "@hookimpl",
     "did you mean dualtip_state_entered?"),
    ("def dualtip_couplings():\n    return {}\n", "def dualtip_couplings",
     "dualtip_couplings is not marked @hookimpl"),
    ("x = 1\n", "from dualtip", "provides no dualtip hook"),
    ("@hookimpl\ndef dualtip_state_entered(state, colour):\n    pass\n", "from dualtip",
     "colour"),
    ("1 / 0\n", "1 / 0", "importing it raised ZeroDivisionError: division by zero"),
    ("raise SystemExit(0)\n", "SystemExit", "importing it raised SystemExit: 0"),
    ("import no_such_module_of_ours\n", None, "No module named 'no_such_module_of_ours'"),
    ("class Boom(Exception):\n    def __str__(self):\n        raise RuntimeError\n"
     "@hookimpl\ndef dualtip_couplings():\n    raise Boom\n", "raise Boom",
     "dualtip_couplings raised Boom: (its message cannot be printed)"),
], ids=["list", "not-callable", "name-not-text", "misspelt", "misspelt-observer",
        "not-marked", "no-hooks", "bad-hook-argument", "raises-at-import", "exits-at-import",
        "import-error", "unprintable-exception"])
def test_a_broken_plugin_module_is_one_located_error(tmp_path, capsys, body, needle, message):
    path = plugin(tmp_path, body)
    status, err = validate(capsys, "--plugin", str(path))
    assert status == 2
    assert len(err) == 1 and message in err[0]
    where = f"{path}:{line_of(path, needle)}: " if needle else ""
    assert err[0].startswith(f"dualtip: error: {where}")


@pytest.mark.parametrize(("body", "message"), [
    (coupling().replace("(self, params, axis)", "(self, params)"),
     "factory(params, axis) cannot be called with 2 argument(s)"),
    (coupling(init="raise ValueError('no params')"),
     "factory(params, axis) raised ValueError: no params"),
    (coupling(call="return float('nan')"), "returned nan on a first call"),
    (coupling(call="return 1j"), "returned 1j on a first call"),
    (coupling(call="return [0.0]"), "returned [0.0] on a first call"),
    (coupling(call="return True"), "returned True on a first call"),
    (coupling(call="signals.nope"), "its coupling raised AttributeError"),
    (coupling(extra="def __repr__(self):\n                raise KeyError('repr')"),
     "its coupling raised KeyError: 'repr'"),
    (coupling().replace("def reset(self):", "def reset(self, now):"),
     "its coupling raised TypeError"),
    (coupling().replace("def reset(self):\n                pass", ""),
     "built a Law: a coupling is callable as coupling(signals, dt) and has reset()"),
], ids=["signature", "factory-raises", "nan", "complex", "list", "bool", "call-raises",
        "repr-raises", "reset-signature", "no-reset"])
def test_a_coupling_is_dry_built_at_validate(tmp_path, capsys, body, message):
    path = plugin(tmp_path, body)
    status, err = validate(capsys, "--plugin", str(path))
    assert status == 2
    assert len(err) == 1
    assert f"{path}:" in err[0] and "plugin " in err[0] and "dualtip_couplings coupling 'law'" \
        in err[0] and message in err[0]


def test_run_refuses_a_broken_coupling_before_the_first_tick(tmp_path, capsys):
    path = plugin(tmp_path, coupling().replace("(self, params, axis)", "(self, params)"))
    status = main(["run", str(PROTOCOL), "--plugin", str(path), "--json"])
    captured = capsys.readouterr()
    assert status == 2
    assert captured.out == ""  # no summary: nothing ticked
    assert "dualtip_couplings coupling 'law'" in captured.err


def test_a_coupling_used_by_a_task_is_built_with_its_parameters(tmp_path, capsys):
    path = plugin(tmp_path, coupling(init="assert (axis, params.k_z) == ('z', 7e4), "
                                          "(axis, params.k_z)"))
    protocol = tmp_path / "protocol.yaml"
    text = PROTOCOL.read_text().replace("../config/", f"{ROOT}/config/")
    protocol.write_text(text + "    k_z: 7e4 N/m\n    couplings: {coarse.lowerI.z: law}\n")
    assert main(["validate", str(protocol), "--plugin", str(path)]) == 0
    protocol.write_text(text + "    couplings: {coarse.lowerI.z: law}\n")
    assert main(["validate", str(protocol), "--plugin", str(path)]) == 2
    assert "raised AssertionError: ('z', 1000000.0)" in capsys.readouterr().err


DETECTORS = """
from dualtip.plugins.detectors import dualtip_detectors as builtin

def broken_surface(spec, run):
    raise RuntimeError("no surface today")

@hookimpl
def dualtip_detectors():
    return {**builtin(), "surface": BROKEN}
"""


@pytest.mark.parametrize(("broken", "message"), [
    ("broken_surface", "factory(spec, run) raised RuntimeError: no surface today"),
    ("lambda spec, run: 42", "built a int, not a callable check(reading, signals)"),
    ("lambda spec: None", "factory(spec, run) cannot be called with 2 argument(s)"),
], ids=["raises", "not-callable", "signature"])
def test_a_detector_is_dry_built_at_validate(tmp_path, capsys, broken, message):
    path = plugin(tmp_path, DETECTORS.replace("BROKEN", broken))
    status, err = validate(capsys, "--plugin", str(path), "--disable-plugin", "detectors")
    assert status == 2
    assert len(err) == 1
    assert "dualtip_detectors detector 'surface'" in err[0] and message in err[0]
    assert err[0].startswith(f"dualtip: error: {path}:")


def test_an_automation_is_dry_built_at_validate(tmp_path, capsys):
    path = plugin(tmp_path, """
        from dualtip.plugins.automations import dualtip_automations as builtin

        @hookimpl
        def dualtip_automations():
            return {**builtin(), "lower": lambda spec, run: None}
        """)
    status, err = validate(capsys, "--plugin", str(path), "--disable-plugin", "automations")
    assert status == 2
    assert "automation 'lower': factory(spec, run, reading) cannot be called" in err[0]


def test_a_leaf_using_a_disabled_plugin_is_an_error(capsys):
    status, err = validate(capsys, "--disable-plugin", "couplings")
    assert status == 2
    assert any("tasks.0.kind: leaf alignI.explore uses coupling 'amplitude_x', which no "
               "plugin provides (is its plugin disabled?); available: none" in line
               for line in err)


def test_a_phase_group_must_be_a_group_spec(tmp_path, capsys):
    path = plugin(tmp_path, "@hookimpl\ndef dualtip_phase_groups():\n"
                            "    return {'extra': {'leaves': []}}\n")
    status, err = validate(capsys, "--plugin", str(path))
    assert status == 2
    assert "phase group 'extra': is a dict, not a dualtip.supervisor.machine.groups.GroupSpec" \
        in err[0]


def test_a_plugin_file_given_by_path_is_loaded(tmp_path):
    path = plugin(tmp_path, coupling(call="return -1.0"))
    registry = build_registry([str(path)])
    assert registry.provided["couplings"]["law"].source == str(path)
    assert registry.imported == (str(path),)
    assert registry.get("couplings", "law")(None, "x")(None, 1e-3) == -1.0


def test_a_protocol_plugin_file_is_relative_to_the_protocol(tmp_path, capsys):
    (tmp_path / "lab").mkdir()
    path = plugin(tmp_path / "lab", coupling())
    protocol = tmp_path / "lab" / "protocol.yaml"
    protocol.write_text(PROTOCOL.read_text().replace("../config/", f"{ROOT}/config/")
                        + "    couplings: {coarse.lowerI.z: law}\nplugins: [lab_plugin.py]\n")
    assert main(["validate", str(protocol)]) == 0
    assert f"imported plugin module {path}" in capsys.readouterr().out
    protocol.write_text(protocol.read_text().replace("[lab_plugin.py]", "[elsewhere/x.py]"))
    assert main(["validate", str(protocol)]) == 2
    err = capsys.readouterr().err
    assert f"{protocol}:" in err and ": plugins.0: no plugin file " in err


def test_a_missing_plugin_file_is_an_error(tmp_path):
    with pytest.raises(PluginError, match="no such file"):
        build_registry([str(tmp_path / "absent.py")])


OBSERVERS = """
SEEN = []

@hookimpl
def dualtip_state_entered(state, event, t):
    SEEN.append(state)
    if len(SEEN) == 2:
        raise ValueError("observer broke")

@hookimpl
def dualtip_run_finished(summary):
    SEEN.append("finished")
"""

WATCHER = """
SEEN = []

@hookimpl
def dualtip_state_entered(state, event, t):
    SEEN.append(state)
"""


def test_an_observer_that_raises_is_dropped_and_the_run_goes_on(tmp_path, capsys,
                                                                monkeypatch):
    broken = plugin(tmp_path, OBSERVERS, "broken_observer")
    watcher = plugin(tmp_path, WATCHER, "watcher")
    status = main(["run", str(PROTOCOL), "--plugin", str(broken), "--plugin", str(watcher),
                   "--max-time", "3", "--json"])
    captured = capsys.readouterr()
    import sys

    seen_broken = sys.modules["dualtip_plugin_broken_observer"].SEEN
    seen_watcher = sys.modules["dualtip_plugin_watcher"].SEEN
    assert status == 1  # the time limit, as without the observer
    assert captured.err.splitlines() == [
        f"dualtip: warning: plugin {str(broken)!r}: dualtip_state_entered raised ValueError: "
        "observer broke; its observers are dropped"]
    assert seen_broken == seen_watcher[:2]  # dropped after its failure, run_finished included
    assert len(seen_watcher) > 2 and '"final_state"' in captured.out


def test_a_relative_plugin_path_is_relative_to_the_working_directory(tmp_path, capsys,
                                                                    monkeypatch):
    plugin(tmp_path, coupling())
    monkeypatch.chdir(tmp_path)
    status, err = validate(capsys, "--plugin", "./lab_plugin.py")
    assert (status, err) == (0, [])
