"""`dualtip run`: the JSON summary and the exit statuses, through the real console script."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from dualtip.supervisor.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"


def dualtip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dualtip.supervisor.cli.main", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_run_json_prints_the_summary_last():
    done = dualtip("run", str(PROTOCOL), "--json", "--seed", "3")
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    for key in ("ok", "final_state", "sim_time_s", "wall_time_s", "ticks", "tasks"):
        assert key in summary
    assert done.returncode == (0 if summary["ok"] else 1)
    assert summary["seed"] == 3
    assert summary["ticks"] > 0 and summary["sim_time_s"] > 0


def test_run_that_cannot_finish_exits_1(cli_run):
    status, summary, _ = cli_run("pick_place.yaml", "--max-time", "0.5")
    assert status == 1
    assert summary["ok"] is False
    assert summary["final_state"].startswith("task1.")


def test_missing_protocol_exits_2():
    done = dualtip("run", "no/such/protocol.yaml")
    assert done.returncode == 2
    assert "no/such/protocol.yaml: cannot read file" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("args,message", [
    (["run", str(PROTOCOL), "--max-time", "-1"], "--max-time: must be greater than 0"),
    (["bench", "guide", "--d", "0.3"], "--d: '0.3' is not in a unit of m"),
    (["bench", "guide", "--d", "banana"], "cannot read 'banana' as a quantity in m"),
    (["bench", "loop", "--seconds", "0"], "--seconds: must be greater than 0"),
    (["bench", "pyramid", "--trials", "two"], "--trials: expected a int"),
], ids=["max-time", "d-unitless", "d-nonsense", "seconds", "trials"])
def test_bad_options_exit_2_with_a_usage_message(args, message, capsys):
    assert main(args) == 2, "in this process: the usage error is argparse's, not the shell's"
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
