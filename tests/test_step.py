"""``dualtip step``: the phases it stops at, in order, and what each command does."""

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.machine.hierarchy import TERMINAL
from dualtip.supervisor.run import RunOptions, prepare

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"
COARSE = [f"task1.coarse.{leaf}" for leaf in ("place", "level", "lowerII", "retractII",
                                              "calibrate", "lowerI", "retractI")]
CODE = "import sys; from dualtip.supervisor.cli.main import main; sys.exit(main(sys.argv[1:]))"


def phases(output: str) -> list[str]:
    """The states of the ``== STATE  (t = …)`` headers, in order (on a terminal a header
    follows the ``step> `` prompt on the same line)."""
    lines = (line.removeprefix("step> ") for line in output.splitlines())
    return [line.split()[1] for line in lines if line.startswith("== ")]


def step(commands: str, *args: str, stdin=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CODE, "step", str(PROTOCOL), *args],
        input=None if stdin is not None else commands, stdin=stdin, capture_output=True,
        text=True, timeout=120, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )


def test_piped_commands_stop_at_each_coarse_phase_in_order():
    result = step("next\nnext\nnext\nnext\nnext\ncontinue\n", "--json")
    assert result.returncode in (0, 1), result.stderr
    seen = phases(result.stdout)
    assert seen[:len(COARSE)] == COARSE
    assert seen[-1] in TERMINAL
    summary = json.loads(result.stdout.splitlines()[-1])
    assert summary["final_state"] == seen[-1]
    assert result.returncode == (0 if summary["ok"] else 1)
    assert "step> next" in result.stdout and "step> continue" in result.stdout


def test_quit_is_the_reason_in_the_summary():
    result = step("next\nquit\n", "--json")
    summary = json.loads(result.stdout.splitlines()[-1])
    assert (summary["final_state"], summary["reason"]) == (COARSE[1], "quit by the operator")
    assert result.returncode == 1


def test_each_stop_shows_switches_couplings_readings_and_prompt():
    result = step("quit\n")
    block = result.stdout.split("== task1.coarse.place")[1].split("step>")[0]
    assert "actuator: piezotube" in block and "photodiode: none" in block
    assert "couplings: none" in block
    assert "readings: A_I" in block and "F_II" in block and "tip (x,y,z)" in block
    assert "prompt: bring both tips beside sphere s1" in block


def run_in_process(commands: str, monkeypatch, capsys, *args: str) -> tuple[int, str]:
    monkeypatch.setattr(sys, "stdin", io.StringIO(commands))
    status = main(["step", str(PROTOCOL), *args])
    return status, capsys.readouterr().out


@pytest.mark.parametrize(("commands", "stops", "final"), [
    ("next\nquit\n", COARSE[:2], "task1.coarse.level"),
    ("next\n", COARSE[:2], "task1.coarse.level"),
    ("next\nabort\n", [*COARSE[:2], "failed"], "failed"),
    ("\n\n", COARSE[:3], "task1.coarse.lowerII"),
], ids=["quit", "end-of-input-quits", "abort", "empty-line-is-next"])
def test_command_ends_the_run_where_expected(monkeypatch, capsys, commands, stops, final):
    status, out = run_in_process(commands, monkeypatch, capsys)
    assert phases(out) == stops
    assert status == 1
    assert f"final state {final}" in out


def test_status_help_and_unknown_keep_the_phase(monkeypatch, capsys):
    status, out = run_in_process("status\nhelp\nfly\nquit\n", monkeypatch, capsys)
    assert status == 1
    assert phases(out) == [COARSE[0], COARSE[0]]
    assert "continue  run to the end" in out
    assert "unknown command 'fly'; try help" in out


def test_again_is_fired_only_where_the_machine_has_it(monkeypatch, capsys):
    run = prepare(RunOptions(protocol=PROTOCOL))
    available = "again" in run.supervisor.machine.get_triggers(COARSE[0])
    _, out = run_in_process("again\nquit\n", monkeypatch, capsys)
    assert ("again: not available in task1.coarse.place" in out) is not available


def test_continue_prints_one_line_per_phase_to_the_end(monkeypatch, capsys):
    _, out = run_in_process("continue\n", monkeypatch, capsys)
    seen = phases(out)
    assert seen[:len(COARSE)] == COARSE and seen[-1] in TERMINAL
    assert out.count("readings:") == 1


def test_on_a_terminal_commands_are_read_with_a_prompt():
    controller, terminal = os.openpty()
    try:
        os.write(controller, b"next\ncontinue\n")
        result = step("", stdin=terminal)
    finally:
        os.close(controller)
        os.close(terminal)
    assert phases(result.stdout)[:2] == COARSE[:2]
    assert result.stdout.count("step> ") == 2
