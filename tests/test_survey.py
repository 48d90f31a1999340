"""The survey of a pocket's spheres (``survey`` phase): Tip I reads each support's top, the
scene estimate takes it as the sphere's diameter, and the sphere stacked into their pocket
goes where they truly leave it.

A first layer as in protocols/pyramid.yaml (20 nm gaps), on the map exactly but for a
support 100 nm smaller than the map says (``map_radius_offsets``): the map's pocket then
lies ≈ 0.13 µm from the true one, and a sphere set down there stays on a flank (the
contact adheres). bench pyramid seeds 15 and 20 failed so, on supports whose alignment
fitted their radii 55 and 106 nm small.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from dualtip.supervisor.estimation.layout import pocket
from dualtip.supervisor.inputs.protocol import PickPlace
from dualtip.supervisor.machine.groups import task_groups
from dualtip.supervisor.run import RunOptions, prepare, summarise

ROOT = Path(__file__).resolve().parent.parent
R = 2.5e-6
SIDE = 2 * R + 20e-9
L = SIDE / math.sqrt(3.0)
LAYER = [(0.0, L), (L * math.cos(-math.pi / 6), -L / 2), (-L * math.cos(-math.pi / 6), -L / 2)]
SMALLER = -100e-9
"""m: s2's true radius against the map's."""

PROTOCOL = """\
name: stack into a pocket on a wrong map
rig: {root}/config/rig.yaml
sim: {root}/config/sim.yaml
seed: 1
sim_overrides:
  map_error: {{position: 0 um, radius: 0 um}}
  {offsets}
scene:
  spheres:
{layer}
    - {{id: s4, position: [10.392 um, 6 um], radius: 2.5 um}}
tasks:
  - kind: pick_place
    sphere: s4
    target: {{pocket: [s1, s2, s3]}}
    feedback: assist
    place_on: spheres
    transport_height: 6 um
"""


def stacking(tmp_path, offsets: str, until: str | None = None, max_time: float = 150.0):
    """Run the one stacking task to its end (or until the state contains ``until``)."""
    spheres = "\n".join(f"    - {{id: s{i}, position: [{x * 1e6:.4f} um, {y * 1e6:.4f} um], "
                        f"radius: 2.5 um}}" for i, (x, y) in enumerate(LAYER, start=1))
    path = tmp_path / "stack.yaml"
    path.write_text(PROTOCOL.format(root=ROOT, layer=spheres, offsets=offsets))
    run = prepare(RunOptions(protocol=path, max_time=max_time))
    if until is None:
        run.loop.run()
        return run
    loop, sup, clock = run.loop, run.supervisor, run.setup.clock
    loop.start()
    deadline = clock.now()
    while not sup.finished and deadline < max_time and until not in sup.state:
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
    return run


def test_the_surveyed_top_corrects_the_pocket_and_the_stacked_sphere_rests_in_it(tmp_path):
    run = stacking(tmp_path, f"map_radius_offsets: {{s2: {SMALLER * 1e9:.0f} nm}}")
    truth = {name: run.evaluator.sphere(name) for name in ("s1", "s2", "s3", "s4")}
    assert truth["s2"][1] == pytest.approx(R + SMALLER)
    mapped = [((x, y, R), R) for x, y in LAYER]
    true_pocket = pocket([truth[name] for name in ("s1", "s2", "s3")], truth["s4"][1])
    map_pocket = pocket(mapped, truth["s4"][1])
    assert math.dist(map_pocket[:2], true_pocket[:2]) > 100e-9, "the map's pocket is wrong"

    summary = summarise(run)
    x, y, _ = truth["s4"][0]
    assert math.hypot(x - true_pocket[0], y - true_pocket[1]) < 60e-9
    assert summary["ok"], summary.get("reason")
    notes = run.supervisor.run.tasks[0].notes
    scene = run.supervisor.run.scene
    for name in ("s1", "s2", "s3"):
        assert notes[f"survey_{name}"] == pytest.approx(2 * truth[name][1], abs=10e-9)
        assert scene.radius(name) == pytest.approx(truth[name][1], abs=8e-9)
        assert scene.sources(name)["radius"] == "survey"
    for sphere, (lx, ly) in zip(("s1", "s2", "s3"), LAYER, strict=True):
        assert math.hypot(truth[sphere][0][0] - lx, truth[sphere][0][1] - ly) < 1e-9, (
            f"{sphere} stays put: the tip taps its top, never presses it")


def test_a_support_missing_from_where_the_estimate_has_it_fails_the_survey(tmp_path):
    run = stacking(tmp_path, "map_offsets: {s3: [0 um, -6 um]}", until="fault")
    sup = run.supervisor
    assert sup.state == "fault"
    assert "Tip I found no top of sphere s3" in sup.fault_reason
    assert "not where the scene estimate has it" in sup.fault_reason


@pytest.mark.parametrize(("target", "place_on", "surveyed"), [
    ({"pocket": ["s1", "s2", "s3"]}, "spheres", True),
    ([0.0, 0.0], "spheres", False),
    ({"pocket": ["s1", "s2", "s3"]}, "substrate", False),
], ids=["into-a-pocket", "onto-spheres-at-a-point", "pocket-on-the-substrate"])
def test_only_a_sphere_stacked_into_a_pocket_surveys_it_first(target, place_on, surveyed):
    task = PickPlace(kind="pick_place", sphere="s4", target=target, place_on=place_on)
    groups = task_groups(task)
    assert ("survey" in groups) is surveyed
    assert groups[0] == "coarse" and groups[-1] == "release"
    if surveyed:
        assert groups[1] == "survey"


def test_a_supports_sigma_is_aged_by_the_drift_to_the_time_of_the_survey():
    """The top's σ grows as the sample drifts after the estimate (``SceneEstimate.sigma``
    at the survey's time, not at t = 0): 1 nm measured at 10 s, then 20 nm/√s for 100 s."""
    from types import SimpleNamespace

    from dualtip.plugins.automations.survey import supports
    from dualtip.supervisor.estimation.scene import Figure, SceneEstimate, SphereEstimate

    sphere = SphereEstimate(centre=[Figure(1e-6, 1e-9, "alignment", 10.0),
                                    Figure(2e-6, 1e-9, "alignment", 10.0),
                                    Figure(R, 1e-9, "alignment", 10.0)],
                            radius=Figure(R, 0.0, "alignment", 10.0))
    run = SimpleNamespace(scene=SceneEstimate({"s1": sphere}, drift=20e-9),
                          task=SimpleNamespace(task=SimpleNamespace(
                              target=SimpleNamespace(spheres=["s1"]))))
    ((name, xy, top, sigma),) = supports(run, 110.0)
    assert (name, xy, top) == ("s1", (1e-6, 2e-6), 2 * R)
    assert sigma == pytest.approx(math.sqrt(1e-18 + 400e-18 * 100.0))  # 200 nm, not 1 nm
    assert supports(run, 10.0)[0][3] == pytest.approx(1e-9)
