"""An event fired in a state that does not accept it is rejected: the state is kept, one
warning is logged, the run records ``invalid:<event>`` (events, recording, summary,
observer hook), and the run goes on."""

from __future__ import annotations

import importlib
import logging
from pathlib import Path

import pytest
import yaml
from dualtip.supervisor.machine.hierarchy import Supervisor
from dualtip.supervisor.records.hdf5 import load
from dualtip.supervisor.records.run_recorder import RunRecorder
from dualtip.supervisor.run import RunOptions, prepare, summarise

ROOT = Path(__file__).resolve().parents[1]
PICK_PLACE = ROOT / "protocols" / "pick_place.yaml"
LEVEL = "task1.coarse.level"
LOGGER = "dualtip.supervisor.machine.hierarchy"

EAGER = '''
from dualtip.supervisor.hookspecs import hookimpl

REJECTED = []

def eager(spec, run):
    """Fires ``contact`` on the first FIRES ticks of its leaf."""
    ticks = [0]

    def check(reading, signals):
        ticks[0] += 1
        return "contact" if ticks[0] <= FIRES else None

    return check

@hookimpl
def dualtip_detectors():
    return {"eager": eager}

@hookimpl
def dualtip_event_rejected(event, state, t):
    REJECTED.append((event, state, t))
'''
FIRES = 5


@pytest.fixture
def eager_plugin(tmp_path, monkeypatch):
    """A plugin module whose detector ``eager`` fires ``contact`` on its leaf's first ticks."""
    name = f"lab_eager_{tmp_path.name}"
    (tmp_path / f"{name}.py").write_text(EAGER.replace("FIRES", str(FIRES)))
    monkeypatch.syspath_prepend(str(tmp_path))
    return name


def protocol(tmp_path: Path, **task) -> Path:
    document = yaml.safe_load(PICK_PLACE.read_text())
    document.update(rig=str(ROOT / "config" / "rig.yaml"), sim=str(ROOT / "config" / "sim.yaml"))
    document["tasks"][0].update(task)
    path = tmp_path / "protocol.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def warnings_of(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records
            if r.name == LOGGER and r.levelno == logging.WARNING]


@pytest.mark.parametrize("confirm", [False, True], ids=["automatic", "confirm-mode"])
def test_a_detector_firing_an_event_its_leaf_lacks_is_recorded_not_dropped(
        tmp_path, caplog, eager_plugin, confirm):
    path = protocol(tmp_path, detectors={"coarse.level": ["eager"]}, confirm=confirm)
    run = prepare(RunOptions(protocol=path, plugins=(eager_plugin,), max_time=3.0))
    recording = tmp_path / "run.h5"
    recorder = RunRecorder(run, recording)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        run.loop.run()
    summary = summarise(run)
    recorder.close(summary)

    invalid = [e for e in run.events if e[1].startswith("invalid:")]
    assert [e[1:] for e in invalid] == [("invalid:contact", LEVEL, LEVEL)]
    entered = next(t for t, _, _, dest in run.events if dest == LEVEL)
    assert invalid[0][0] == pytest.approx(entered + run.loop.dt)  # the leaf's first tick
    assert warnings_of(caplog) == [f"event 'contact' is not accepted in state {LEVEL} at "
                                   f"t = {invalid[0][0]:.3f} s: recorded as invalid:contact, "
                                   "state kept"]
    assert summary["invalid_events"] == [{"state": LEVEL, "event": "contact", "count": FIRES}]
    # the run went on (in confirm mode the rejected event was not made to wait for a confirm,
    # which would have held the leaf for good)
    assert any(dest == "task1.coarse.lowerII" for *_, dest in run.events)
    recorded = [e for e in load(recording).events if e["event"].startswith("invalid:")]
    assert recorded == [{"t_s": invalid[0][0], "event": "invalid:contact", "source": LEVEL,
                         "dest": LEVEL}]
    seen_by_observer = importlib.import_module(eager_plugin).REJECTED
    assert seen_by_observer == [("contact", LEVEL, invalid[0][0])]


@pytest.fixture
def started(caplog):
    """A prepared pick-and-place run on its first leaf, ``task1.coarse.place``."""
    run = prepare(RunOptions(protocol=PICK_PLACE))
    run.loop.start()
    caplog.set_level(logging.WARNING, logger=LOGGER)
    return run


def test_an_operator_command_the_state_lacks_is_rejected_once_per_visit(started, caplog):
    sup: Supervisor = started.supervisor
    place = "task1.coarse.place"
    assert sup.fire("again") is False
    assert sup.fire("again") is False
    assert sup.state == place
    assert [e[1:] for e in started.events[1:]] == [("invalid:again", place, place)]
    assert len(warnings_of(caplog)) == 1 and "'again'" in warnings_of(caplog)[0]
    assert sup.fire("confirm") is True and sup.state == LEVEL
    assert sup.fire("confirm") is False and sup.fire("again") is False
    assert [e[1] for e in started.events[1:]] == ["invalid:again", "confirm", "invalid:confirm",
                                                  "invalid:again"]
    assert sup.rejected == {(place, "again"): 2, (LEVEL, "confirm"): 1, (LEVEL, "again"): 1}
    assert len(warnings_of(caplog)) == 3


def test_a_name_no_state_knows_is_rejected_too(started, caplog):
    sup = started.supervisor
    assert sup.fire("fly") is False
    assert sup.state == "task1.coarse.place"
    assert started.events[-1][1:] == ("invalid:fly", "task1.coarse.place", "task1.coarse.place")
    assert summarise(started)["invalid_events"] == [
        {"state": "task1.coarse.place", "event": "fly", "count": 1}]


def test_a_run_without_rejections_has_no_invalid_events(started):
    assert "invalid_events" not in summarise(started)
