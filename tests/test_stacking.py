"""Stacking in the simulator (issue 5 item 3): a sphere let go over others stays where it
first touches them (adhesion, issue 14: in their pocket only when let go above it); placing
stops on the first layer; too low a transport knocks the sphere out."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from dualtip.plugins.sim.contacts import SETTLE_STEP, resting_height, seat, settle
from dualtip.plugins.sim.world import Sphere
from dualtip.supervisor.run import RunOptions, prepare

ROOT = Path(__file__).resolve().parent.parent
R = 2.5e-6
SIDE = 2 * R + 20e-9
"""Centre distance of the first layer: touching plus 20 nm, as in protocols/pyramid.yaml."""
L = SIDE / math.sqrt(3.0)
LAYER = [(0.0, L), (L * math.cos(-math.pi / 6), -L / 2), (-L * math.cos(-math.pi / 6), -L / 2)]
POCKET = R + math.sqrt((2 * R) ** 2 - L * L)
"""Analytic centre height of a sphere of radius R in the pocket of the layer (m)."""


def layer() -> list[Sphere]:
    return [Sphere(f"s{i}", [x, y, R], R, 0.07) for i, (x, y) in enumerate(LAYER, start=1)]


def test_a_sphere_released_above_their_pocket_rests_in_it():
    top = Sphere("s4", [0.0, 0.0, 9e-6], R, 0.07)
    settle(top, layer())
    assert top.centre == [0.0, 0.0, pytest.approx(POCKET, rel=1e-12)]


@pytest.mark.parametrize("offset", [(0.4e-6, -0.3e-6), (-0.6e-6, 0.5e-6)],
                         ids=["off-centre", "far-off-centre"])
def test_a_sphere_released_off_the_pocket_sticks_where_it_first_touches(offset):
    spheres = layer()
    top = Sphere("s4", [offset[0], offset[1], 9e-6], R, 0.07)
    settle(top, spheres)
    assert top.centre[:2] == list(offset), "no roll down into the pocket: it adheres"
    assert top.centre[2] == pytest.approx(resting_height(R, *offset, spheres), rel=1e-12)
    assert top.centre[2] > POCKET + 0.05e-6
    assert min(math.dist(top.centre, o.centre) for o in spheres) == pytest.approx(2 * R)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.4e-6, -0.3e-6), (-0.6e-6, 0.5e-6)],
                         ids=["above", "off-centre", "far-off-centre"])
def test_a_sphere_of_the_prepared_scene_is_seated_in_their_pocket(offset):
    spheres = layer()
    top = Sphere("s4", [offset[0], offset[1], 9e-6], R, 0.07)
    seat(top, spheres)
    x, y, z = top.centre
    assert math.hypot(x, y) < 20e-9
    assert z == pytest.approx(POCKET, abs=2 * SETTLE_STEP)
    for other in spheres:
        assert math.dist(top.centre, other.centre) >= 2 * R - 1e-12


def test_a_sphere_released_beside_the_layer_falls_to_the_substrate():
    top = Sphere("s4", [12e-6, 0.0, 7e-6], R, 0.07)
    settle(top, layer())
    assert top.centre == [12e-6, 0.0, R]


def test_the_support_is_the_highest_contact_below():
    assert resting_height(R, 0.0, 0.0, layer()) == pytest.approx(POCKET, rel=1e-12)
    assert resting_height(R, 20e-6, 0.0, layer()) == R


PROTOCOL = """\
name: place on the first layer
rig: {root}/config/rig.yaml
sim: {root}/config/sim.yaml
seed: {seed}
sim_overrides: {{map_error: {{position: 0 um, radius: 0 um}}}}  # placing's physics, on the map
scene:
  spheres:
{layer}
    - {{id: s4, position: [10.392 um, 6 um], radius: 2.5 um}}
tasks:
  - kind: pick_place
    sphere: s4
    target: [0 um, 0 um]
    feedback: assist
    place_on: spheres
{k_z}
"""


def place_on_layer(tmp_path, seed: int, k_z: str | None, until: str, max_time: float):
    spheres = "\n".join(f"    - {{id: s{i}, position: [{x * 1e6:.4f} um, {y * 1e6:.4f} um], "
                        f"radius: 2.5 um}}" for i, (x, y) in enumerate(LAYER, start=1))
    path = tmp_path / "stack.yaml"
    path.write_text(PROTOCOL.format(root=ROOT, seed=seed, layer=spheres,
                                    k_z=f"    k_z: {k_z}" if k_z else ""))
    run = prepare(RunOptions(protocol=path, max_time=max_time))
    loop, sup, world = run.loop, run.supervisor, run.evaluator.world
    clock = run.setup.clock
    loop.start()
    deadline = clock.now()
    stop = {}
    while not sup.finished and deadline < max_time:
        loop.tick()
        if until in sup.state and not stop:
            stop = {"state": sup.state, "centre": list(world.sphere("s4").centre)}
            break
        deadline += loop.dt
        clock.wait_until(deadline)
    return run, stop


@pytest.mark.parametrize("seed", [1, 3], ids=lambda s: f"seed{s}")
def test_placing_stops_on_the_first_layer(tmp_path, seed):
    run, stop = place_on_layer(tmp_path, seed, "7e4 N/m", "pickplace.F", 90.0)
    assert stop, "the vertical stop fired"
    log = [what for _, what in run.evaluator.world.grip.log]
    assert log[:2] == ["grip", "pulloff"] and log[2] == "snap"
    x, y, z = stop["centre"]
    assert z - R > 4e-6, "the sphere stopped on the layer, not on the substrate"
    assert z == pytest.approx(resting_height(R, x, y, layer()), abs=0.2e-6)
    for sphere, (lx, ly) in zip(run.evaluator.world.spheres[:3], LAYER, strict=True):
        assert sphere.centre == pytest.approx([lx, ly, R], abs=1e-9), "the layer stays put"


def test_the_released_sphere_rests_in_the_pocket(tmp_path):
    run, stop = place_on_layer(tmp_path, 1, "7e4 N/m", "done", 120.0)
    assert stop
    x, y, z = run.evaluator.world.sphere("s4").centre
    assert math.hypot(x, y) < 50e-9
    assert z == pytest.approx(POCKET, abs=20e-9)


def test_too_low_a_transport_drags_the_first_layer_apart(tmp_path):
    """The default k_z carries the sphere below the first layer's tops: it rolls the layer
    spheres it meets aside (the grip holds far more than they resist) and the pocket is gone."""
    run, stop = place_on_layer(tmp_path, 1, None, "pickplace.DE", 90.0)
    assert stop, "the transport reached the placing step"
    log = [what for _, what in run.evaluator.world.grip.log]
    assert "shoved" in log and "knocked" not in log
    moved = [math.dist(sphere.centre[:2], place) for sphere, place in
             zip(run.evaluator.world.spheres[:3], LAYER, strict=True)]
    assert max(moved) > 0.5e-6
    assert run.evaluator.world.sphere("s4").held
