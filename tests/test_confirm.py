"""Confirm mode: automatic transitions wait for the operator, holding the rig meanwhile."""

from __future__ import annotations

from pathlib import Path

from dualtip.supervisor.machine.hierarchy import AWAITING_CONFIRM
from dualtip.supervisor.run import RunOptions, prepare, summarise

ROOT = Path(__file__).resolve().parent.parent


def confirm_protocol(tmp_path) -> Path:
    text = (ROOT / "protocols" / "pick_place.yaml").read_text()
    text = text.replace("../config/", f"{ROOT}/config/")
    path = tmp_path / "confirm.yaml"
    path.write_text(text.replace("    feedback: assist", "    feedback: assist\n    confirm: true"))
    return path


def test_a_detected_surface_waits_for_confirm_with_the_tip_held(tmp_path):
    run = prepare(RunOptions(protocol=confirm_protocol(tmp_path), max_time=120.0))
    loop, sup, clock = run.loop, run.supervisor, run.setup.clock
    loop.start()
    deadline = 0.0
    while not (sup.pending == "surface" and sup.state.endswith("lowerI")) and deadline < 30.0:
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
    assert sup.phase.spec.prompt == f"surface: {AWAITING_CONFIRM}"
    held = list(sup.run.setpoints["motorized"])
    lowest = held[2]
    while sup.state.endswith("lowerI") and deadline < 30.0:
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
        lowest = min(lowest, sup.run.setpoints["motorized"][2])
    assert lowest == held[2], "Tip I was not lowered further while waiting"
    assert sup.state == "task1.coarse.retractI", "the simulated operator confirmed"


def test_a_confirm_mode_run_completes_with_the_operator_confirming(tmp_path):
    run = prepare(RunOptions(protocol=confirm_protocol(tmp_path), max_time=120.0))
    run.loop.run()
    summary = summarise(run)
    assert summary["ok"] and summary["tasks"][0]["outcome"] == "placed"
    assert summary["tasks"][0]["error_nm"] <= 100
