"""Tip alignment end to end on the simulated rig: states, switches, alignment error."""

from pathlib import Path

import pytest
from dualtip.supervisor.run import RunOptions, prepare, summarise

PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "pick_place.yaml"
ALIGN_STATES = [f"task1.align{tip}.{leaf}" for tip in ("I", "II")
                for leaf in ("explore", "guided", "contact")]


def _run(seed):
    seen = {}
    holder = {}

    def observe(reading, sig, handle, cmd):
        sup = holder["run"].supervisor
        if sup.state not in seen:
            seen[sup.state] = (sup.phase.actuator, sup.phase.photodiode, sig.approach)

    run = prepare(RunOptions(protocol=PROTOCOL, seed=seed, max_time=120.0),
                  observers=(observe,))
    holder["run"] = run
    run.loop.run()
    return run, seen


@pytest.fixture(scope="module", params=[1, 2, 3], ids=lambda s: f"seed{s}")
def aligned(request):
    return _run(request.param)


def test_alignment_states_are_reached_in_order(aligned):
    run, _ = aligned
    states = [dest for _, _, _, dest in run.events]
    reached = [s for s in states if ".align" in s]
    assert reached == ALIGN_STATES
    assert run.supervisor.state == "done"


@pytest.mark.parametrize(("group", "switches"), [
    pytest.param("alignI", ("nanostage", "I", 1.0), id="alignI"),
    pytest.param("alignII", ("piezotube", "II", -1.0), id="alignII"),
])
def test_each_leaf_switches_actuator_photodiode_and_approach_on_entry(aligned, group, switches):
    _, seen = aligned
    for leaf in ("explore", "guided", "contact"):
        assert seen[f"task1.{group}.{leaf}"] == switches


def test_alignment_and_placement_errors_are_within_bounds_off_the_map(aligned):
    """config/sim.yaml's defaults: the truth off the map (σ 0.3 µm, ±0.2 µm) and the sim's
    constants 3 % off the calibration."""
    run, _ = aligned
    task = summarise(run)["tasks"][0]
    alignment = task["alignment"]
    assert alignment["I"]["estimator"] == alignment["II"]["estimator"] == "drifting"
    assert alignment["I"]["error_nm"] <= 30.0
    assert alignment["II"]["error_nm"] <= 60.0
    assert (task["outcome"], task["error_nm"] <= 100.0) == ("placed", True)


def test_the_guide_exists_only_after_the_fit(aligned):
    run, _ = aligned
    task = run.supervisor.run.task
    for tip in ("I", "II"):
        assert task.grasp_line[tip] == task.fits[tip].y0
        assert task.fits[tip].n_points >= run.supervisor.run.config.guide.points


def test_the_hysteresis_compensation_brings_tip_II_onto_the_grasp_line(aligned, tmp_path):
    """Same seed without the piezotube compensation: the play's lag (±50 nm) is back in Tip
    II's error at contact; with it the error is a fraction of that. Seed 3: on seed 1 the
    ramped guide (Eq. 4) ends Tip II's approach where the play's lag happens to be small
    (10.6 nm uncompensated against 9.7 nm)."""
    run, _ = aligned
    compensated = summarise(run)["tasks"][0]["alignment"]["II"]["error_nm"]
    assert compensated <= 30.0
    if run.seed != 3:
        return
    text = PROTOCOL.read_text(encoding="utf-8")
    root = PROTOCOL.parent.parent.as_posix()
    text = text.replace("../config/", f"{root}/config/")
    text += "rig_overrides: {piezotube_model: {compensate: false}}\n"
    protocol = tmp_path / "uncompensated.yaml"
    protocol.write_text(text, encoding="utf-8")
    bare = prepare(RunOptions(protocol=protocol, seed=run.seed, max_time=120.0))
    bare.loop.run()
    uncompensated = summarise(bare)["tasks"][0]["alignment"]["II"]["error_nm"]
    assert uncompensated > 2 * compensated


@pytest.mark.parametrize("tip", ["I", "II"])
def test_the_guide_fit_is_used_its_latency_after_the_point_that_completed_it(aligned, tip):
    """The fit runs off the tick (``dualtip.supervisor.tick.offload``): its grasp line is
    taken ``LATENCY`` of rig time after the tick that kept its last point, to the tick."""
    from dualtip.supervisor.tick.offload import LATENCY

    run, _ = aligned
    task = run.supervisor.run.tasks[0]
    points, _ = task.contact_points[tip]
    submitted = task.collectors[tip].times[len(points) - 1]
    assert task.notes[f"localised_at_{tip}"] - submitted == pytest.approx(LATENCY, abs=1e-9)
