"""The adapter protocols of ``dualtip.supervisor.rig`` say exactly what the supervisor calls:
a console written from ``Console`` alone drives ``dualtip step``, and a run whose devices
expose nothing but their protocol's members completes."""

from __future__ import annotations

import inspect
import io
import json
import sys
from pathlib import Path

from dualtip.supervisor.cli.main import main
from dualtip.supervisor.machine.screen import Screen
from dualtip.supervisor.rig import Clock, Console, Haptic, Rig

ROOT = Path(__file__).resolve().parents[1]
PICK_PLACE = ROOT / "protocols" / "pick_place.yaml"


def members(protocol: type) -> dict[str, list[str] | None]:
    """A protocol's public members: a method's parameter names, None for an attribute."""
    methods = {name: list(inspect.signature(value).parameters)
               for name, value in vars(protocol).items()
               if callable(value) and not name.startswith("_")}
    return methods | dict.fromkeys(getattr(protocol, "__annotations__", {}))


SCRIPTED_CONSOLE = '''
from dualtip.plugins.sim.setup import make_setup
from dualtip.supervisor.hookspecs import hookimpl

SHOWN = []


class ScriptedConsole:
    """Console from the protocol alone: answers the screen with the command its script
    gives for the state shown, once, ``after`` polls (ticks) of reading it."""

    def __init__(self, script, after):
        self.script, self.after = script, after
        self.pending, self.polls = None, 0

    def show(self, state, prompt, display):
        SHOWN.append((state, prompt, display))
        self.pending, self.polls = self.script.get(state), 0

    def poll(self):
        self.polls += 1
        if self.polls < self.after:
            return None
        command, self.pending = self.pending, None
        return command


def scripted(rig, request):
    setup, evaluator = make_setup(rig, request)
    setup.console = ScriptedConsole({"task1.coarse.place": "confirm"}, after=100)
    return setup, evaluator


scripted.validate = make_setup.validate


@hookimpl
def dualtip_rig_adapters():
    return {"scripted": scripted}
'''


def test_a_console_written_from_the_protocol_drives_step(tmp_path, monkeypatch, capsys):
    (tmp_path / "lab_console.py").write_text(SCRIPTED_CONSOLE)
    monkeypatch.syspath_prepend(str(tmp_path))
    import lab_console

    assert members(lab_console.ScriptedConsole) == members(Console) == {
        "show": ["self", "state", "prompt", "display"], "poll": ["self"]}
    monkeypatch.setattr(sys, "stdin", io.StringIO("next\nnext\nquit\n"))
    status = main(["step", str(PICK_PLACE), "--plugin", "lab_console", "--rig", "scripted",
                   "--json"])
    out = capsys.readouterr().out
    assert status == 1
    headers = [line.split()[1] for line in out.splitlines() if line.startswith("== ")]
    assert headers == ["task1.coarse.place", "task1.coarse.level", "task1.coarse.lowerII"]
    assert "   prompt     bring both tips beside sphere s1 under the microscope, then confirm" \
        in out
    assert "   prompt     detecting the substrate under Tip II" in out
    shown = lab_console.SHOWN
    assert [state for state, *_ in shown] == headers
    assert all(isinstance(display, Screen) for *_, display in shown)
    summary = json.loads(out.splitlines()[-1])
    assert (summary["final_state"], summary["reason"]) == ("task1.coarse.lowerII",
                                                           "quit by the operator")
    assert "invalid_events" not in summary


STRICT = '''
from types import SimpleNamespace

from dualtip.plugins.sim.setup import make_setup
from dualtip.supervisor.hookspecs import hookimpl
from dualtip.supervisor.rig import Clock, Console, Haptic, Rig


def only(device, protocol):
    """``device`` seen through ``protocol``: its members and nothing else."""
    names = [n for n, v in vars(protocol).items() if callable(v) and not n.startswith("_")]
    names += list(getattr(protocol, "__annotations__", {}))
    return SimpleNamespace(**{name: getattr(device, name) for name in names})


def strict(rig, request):
    setup, evaluator = make_setup(rig, request)
    setup.rig, setup.haptic = only(setup.rig, Rig), only(setup.haptic, Haptic)
    setup.console, setup.clock = only(setup.console, Console), only(setup.clock, Clock)
    return setup, evaluator


strict.validate = make_setup.validate


@hookimpl
def dualtip_rig_adapters():
    return {"strict": strict}
'''


def test_the_supervisor_calls_nothing_beyond_the_protocols(tmp_path, monkeypatch, capsys):
    """Every device is replaced by a namespace holding only its protocol's members (bound
    to the simulated device), so any other call would fail the run; ``step`` runs the same
    loop as ``run`` and wraps the clock."""
    (tmp_path / "lab_strict.py").write_text(STRICT)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "stdin", io.StringIO("continue\n"))
    for protocol in (Rig, Haptic, Console, Clock):
        assert members(protocol), protocol
    status = main(["step", str(PICK_PLACE), "--plugin", "lab_strict", "--rig", "strict",
                   "--json"])
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert (status, summary["final_state"]) == (0, "done")
    assert summary["tasks"][0]["outcome"] == "placed"
