"""Pushing (issue 5 item 2): Tip I in contact rolls the sphere along +x to its target."""

from __future__ import annotations

from pathlib import Path

import pytest
from dualtip.supervisor.inputs.protocol import load_protocol
from dualtip.supervisor.inputs.validate import PlanError
from dualtip.supervisor.run import RunOptions, prepare, summarise

ROOT = Path(__file__).resolve().parent.parent
PROTOCOL = """\
name: push one sphere
rig: {root}/config/rig.yaml
sim: {root}/config/sim.yaml
seed: {seed}
# A push moves its sphere along +x only: to an absolute target it can only make up the
# map's x error, so these tests of pushing itself keep the truth on the map.
sim_overrides: {{map_error: {{position: 0 um, radius: 0 um}}}}
scene:
  spheres:
    - {{id: s1, position: [0 um, 0 um], radius: 2.5 um}}
tasks:
  - kind: push
    sphere: s1
    target: [{target}]
"""


def push_run(tmp_path, seed: int, distance: float):
    """Run a one-sphere push; returns the summary and (t, A, F_x, sphere x) while pushing."""
    path = tmp_path / "push.yaml"
    path.write_text(PROTOCOL.format(root=ROOT, seed=seed, target=f"{distance} um, 0 um"))
    run = prepare(RunOptions(protocol=path, max_time=60.0))
    world, sup = run.evaluator.world, run.supervisor
    samples = []

    def observe(reading, sig, handle, cmd):
        if sup.state.endswith(".push.push"):
            samples.append((sig.t, sig.amplitude, cmd.force[0], world.sphere("s1").centre[0]))

    run.loop.observers.append(observe)
    run.loop.run()
    return run, summarise(run), samples


@pytest.mark.parametrize(("seed", "distance"), [(1, 2.0), (2, 3.0), (4, 1.0)],
                         ids=["seed1-2um", "seed2-3um", "seed4-1um"])
def test_the_sphere_ends_at_the_push_target(tmp_path, seed, distance):
    _, summary, samples = push_run(tmp_path, seed, distance)
    assert summary["final_state"] == "done"
    (task,) = summary["tasks"]
    assert task["outcome"] == "pushed"
    assert task["error_nm"] <= 150.0
    assert abs(task["final_m"][0] - distance * 1e-6) <= 100e-9
    assert task["target_m"][:2] == [pytest.approx(distance * 1e-6), 0.0]
    rolled = samples[-1][3] - samples[0][3]
    assert rolled > 0.8 * distance * 1e-6, "the sphere rolled while the handle was followed"


def test_the_x_feedback_is_repulsive_while_pushing(tmp_path):
    run, _, samples = push_run(tmp_path, 1, 2.0)
    touching = run.loaded.rig.couplings.A_CP
    forces = [force for _, amplitude, force, _ in samples if amplitude < touching]
    assert len(forces) > 1000, "the tip stayed in contact for the push"
    assert max(forces) <= 0.0, "Tip I pushes towards +x: its repulsion points to −x"
    assert sum(forces) / len(forces) < -0.5


def test_the_push_stops_following_the_handle_at_the_target(tmp_path):
    run, summary, samples = push_run(tmp_path, 2, 2.0)
    events = [(event, dest) for _, event, _, dest in run.events]
    assert ("pushed", "task1.push.back") in events
    assert ("backed", "done") in events
    stopped = samples[-1][3]
    assert abs(summary["tasks"][0]["final_m"][0] - stopped) < 20e-9, (
        "backing off leaves the sphere where the push stopped")


@pytest.mark.parametrize("target", ["-2 um, 0 um", "2 um, 0.5 um"], ids=["backwards", "off-line"])
def test_a_push_must_go_towards_plus_x_along_its_line(tmp_path, target):
    path = tmp_path / "push.yaml"
    path.write_text(PROTOCOL.format(root=ROOT, seed=1, target=target))
    with pytest.raises(PlanError, match="a push moves sphere 's1' towards \\+x"):
        load_protocol(path)
