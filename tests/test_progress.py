"""Progress on long commands: on standard error, only on a terminal, never with ``--quiet``;
standard output (``--json``) is the same with or without it."""

import json
import subprocess
import sys

import pytest
from dualtip.supervisor.bench import guide
from dualtip.supervisor.cli.main import main
from terminal import CODE, ROOT, run_with_terminal_stderr

PROTOCOL = "protocols/pick_place.yaml"


def without_wall_time(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "wall_time_s"}


@pytest.fixture(scope="module")
def piped():
    """``run --json`` with nothing on a terminal: the reference output."""
    result = subprocess.run([sys.executable, "-c", CODE, "run", PROTOCOL, "--json"],
                            capture_output=True, text=True, timeout=120, cwd=ROOT)
    return result


def test_a_run_on_a_terminal_shows_its_task_phase_time_and_speed(piped):
    status, out, err = run_with_terminal_stderr("run", PROTOCOL, "--json")
    assert status == piped.returncode == 0
    for phase in ("coarse.", "alignI.", "alignII.", "pickplace.", "release."):
        assert f"task 1/1 pick_place s1 · {phase}" in err  # each drawn once entered
    assert "of 900 s" in err and "× real time" in err
    (line,) = out.splitlines()  # stdout carries the summary alone
    assert without_wall_time(json.loads(line)) == without_wall_time(json.loads(piped.stdout))


def test_quiet_and_pipes_show_no_progress(piped):
    status, out, err = run_with_terminal_stderr("run", PROTOCOL, "--json", "--quiet")
    assert (status, err) == (0, "")
    assert json.loads(out)["final_state"] == "done"
    assert piped.stderr == ""


def test_a_bench_counts_its_trials_on_a_terminal():
    status, out, err = run_with_terminal_stderr(
        "bench", "guide", "--tip", "I", "--trials", "2", "--estimator", "known_radius",
        "--workers", "1", "--json")  # in this process: each run's line too
    assert status == 0
    assert "trials" in err and "/2" in err and "known_radius seed" in err
    assert json.loads(out.splitlines()[-1])["trials"] == 2


def test_the_grid_is_printed_as_a_table_too(monkeypatch, capsys):
    monkeypatch.setattr(guide, "GRID_N", (12,))
    monkeypatch.setattr(guide, "GRID_D", (0.3e-6, 0.2e-6))
    assert main(["bench", "guide", "--grid", "--tip", "I", "--trials", "1",
                 "--estimator", "known_radius"]) == 0
    out = capsys.readouterr().out
    table = out.split("grid: 1 trials per cell\n")[1].splitlines()
    assert table[0].split()[:4] == ["n", "d", "µm", "tip"]
    cells = [line.split()[:4] for line in table[1:3]]
    assert cells == [["12", "0.30", "I", "known_radius"], ["12", "0.20", "I", "known_radius"]]
