"""Which way, and from where, a tip parts from a sphere set down in a pocket
(``release.release_path``, ``release.start_setpoint``).

``bench pyramid`` seed 2: sphere 4 set down in the pocket of spheres 1–3 (the scene estimate
at the release, 165.4 s, below). Tip II's default side (+y) passes sphere 1's flank 3 nm
closer at the end of its 3 µm than −y passes sphere 2's, yet +y is clear for 2 µm — more
than the 1.7 µm Tip II needs to leave the sphere's section — and −y only for 0.3 µm. Judged
by the far ends, the release chose −y, found it blocked, and backed Tip II off along x into
sphere 2's margin: 0.3 µm did not relax the grip's bend, Tip II still pressed with −342 nN
and the run faulted.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from dualtip.plugins.automations.release import PART_MARGIN, PART_SIGMAS, Part, release_path
from dualtip.supervisor.estimation.layout import clearance
from dualtip.supervisor.estimation.scene import SceneEstimate
from dualtip.supervisor.inputs.protocol import PickPlace, Scene
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.machine.hierarchy import new_task_contexts
from dualtip.supervisor.registry import build_registry
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.signals import Signals

ROOT = Path(__file__).resolve().parents[1]
RIG = load_model(RigConfig, ROOT / "config" / "rig.yaml")
T = 165.4
TIP_HEIGHT = 495e-9
"""m: Tip II's contact above sphere 4's bottom at the release (``contact_height``)."""
POCKET = {  # id: (centre (m), radius (m), x–y σ (m)) as estimated at the release
    "s1": ((134e-9, 3574e-9, 2721e-9), 2721e-9, 30e-9),
    "s2": ((2886e-9, -1135e-9, 2712e-9), 2712e-9, 29e-9),
    "s3": ((-2502e-9, -1488e-9, 2674e-9), 2674e-9, 20e-9),
    "s4": ((12.8e-9, 324e-9, 7405e-9), 2982e-9, 40e-9),
}
TIP_OFFSET = 1502e-9
"""m: Tip II's x beyond sphere 4's centre at grasp (``notes["tip_offset_II"]``)."""


def placed_in(layout: dict, mirror: float = 1.0) -> RunContext:
    """A run whose task is sphere s4, just set down on the spheres of ``layout`` (y times
    ``mirror``), each resting where the layout says with its σ."""
    scene = SceneEstimate.from_map(Scene.model_validate({"spheres": [
        {"id": name, "position": [c[0], mirror * c[1], c[2]], "radius": r}
        for name, (c, r, _) in layout.items()]}), RIG.scene_estimate)
    for name, (c, _, sigma) in layout.items():
        scene.move(name, T, "placement", x=(c[0], sigma), y=(mirror * c[1], sigma),
                   z=(c[2], sigma))
    task = PickPlace(kind="pick_place", sphere="s4", target={"pocket": ["s1", "s2", "s3"]},
                     place_on="spheres")
    run = RunContext(config=RIG, registry=build_registry(), setpoints={},
                     tasks=new_task_contexts([task], RIG.couplings, 150e-9), scene=scene)
    run.task.notes["tip_offset_II"] = TIP_OFFSET
    return run


def _path_point(run: RunContext, along: float, direction: float):
    (x, y, z), radius = run.scene.centre("s4"), run.scene.radius("s4")
    return x + TIP_OFFSET, y + direction * along, z - (radius - TIP_HEIGHT)


def _neighbours(run: RunContext):
    return [(c, r, PART_MARGIN + PART_SIGMAS * run.scene.horizontal_sigma(name, T))
            for name, (c, r) in run.scene.resting(exclude="s4").items()]


@pytest.mark.parametrize("mirror", [1.0, -1.0], ids=["seed-2", "mirrored"])
def test_in_the_pocket_a_tip_parts_along_the_side_that_runs_clear_long_enough(mirror):
    run = placed_in(POCKET, mirror)
    radius = run.scene.radius("s4")
    rho = math.sqrt(radius ** 2 - (radius - TIP_HEIGHT) ** 2)
    axis, direction, distance = release_path(run, "II", T, TIP_HEIGHT)
    assert (axis, direction) == (1, mirror)
    assert distance >= rho + PART_MARGIN  # off the sphere's section at the tip's height
    x, y, z = _path_point(run, distance, direction)
    assert clearance(x, y, y, z, _neighbours(run)) > 0.0  # and clear of every margin


def test_a_tip_free_both_ways_parts_the_default_way_its_full_distance():
    alone = {"s4": ((0.0, 0.0, 2982e-9), 2982e-9, 40e-9)}
    run = placed_in(alone)
    assert release_path(run, "II", T, TIP_HEIGHT) == (1, 1.0, RIG.pick_place.release_distance)


JOGGED = 1.2e-6
"""m: how far along +x the operator jogged Tip I's motorized stage by hand (bench pyramid
seed 31, before sphere 4's alignment), unknown to the supervisor's set-point."""


def test_tip_I_parts_from_where_its_stage_was_jogged_not_from_its_last_set_point():
    """Seed 31: parting from the stale set-point, the motorized stage first ran 1.2 µm back
    along −x, and Tip I swept through sphere 3 (pushed 1 µm off; sphere 4 fell)."""
    run = placed_in(POCKET)
    run.task.notes["tip_offset_I"] = TIP_OFFSET
    run.task.notes["tip_height_I"] = TIP_HEIGHT
    last = [-4.772e-6, 5.886e-6, 2.049e-6]
    stage = [last[0] + JOGGED, last[1], last[2]]
    run.setpoints = {"motorized": list(last), "nanostage": [0.0] * 3, "piezotube": [0.0] * 3}
    reading = Reading(t=T, motorized=list(stage))
    spec = LeafSpec("apartI", "apart", actuator="motorized", photodiode="sum", tip="I",
                    automation="part")
    part = Part(spec, run, reading)
    cmd = Command(actuator="motorized")
    sent = []
    for _ in range(20):
        part(reading, Signals(t=T, force_I=-600e-9), cmd, 1e-3)
        sent.append(list(cmd.setpoint))
    for setpoint in sent:
        assert setpoint[0] == pytest.approx(stage[0], abs=1e-9)  # no run back along x
        assert setpoint[2] == pytest.approx(stage[2], abs=1e-9)
    assert abs(sent[-1][1] - stage[1]) > 0.0  # it parts along y from there


SEED_26 = {  # bench pyramid seed 26 at Tip II's release, 171.3 s, once the survey had
    # resolved the pocket from the measured tops: sphere 4 truly in it, its neighbours close
    "s1": ((18.6e-9, 3015.1e-9, 2462.7e-9), 2462.7e-9, 29.2e-9),
    "s2": ((2628.1e-9, -1474.3e-9, 2774.8e-9), 2774.8e-9, 28.7e-9),
    "s3": ((-2657.7e-9, -1744.5e-9, 2500.7e-9), 2500.7e-9, 19.2e-9),
    "s4": ((-627.7e-9, 326.0e-9, 7032.9e-9), 2879.7e-9, 40e-9),
}
SEED_26_HEIGHT = 580.7e-9
SEED_26_OFFSET = 1439.9e-9


def test_a_back_off_cut_short_gives_way_to_a_path_along_y_within_narrower_margins():
    """Seed 26: with every neighbour's 3σ margin both sides along y close within the 1.7 µm
    Tip II needs, and backing off along x meets sphere 2's margin 0.3 µm past the bend:
    Tip II ended still pressed (+156 nN) and the run faulted. Along +y, within margins
    narrowed towards ``PART_MARGIN``, it runs clear."""
    run = placed_in(SEED_26)
    run.task.notes["tip_offset_II"] = SEED_26_OFFSET
    (cx, cy, cz), radius = run.scene.centre("s4"), run.scene.radius("s4")
    below = radius - SEED_26_HEIGHT
    rho = math.sqrt(radius ** 2 - below ** 2)
    x, z = cx + SEED_26_OFFSET, cz - below
    wide = _neighbours(run)
    steps = [k * 20e-9 for k in range(1, int((rho + PART_MARGIN) / 20e-9) + 1)]
    for side in (1.0, -1.0):
        assert min(clearance(x, cy + side * a, cy + side * a, z, wide) for a in steps) < 0.0
    axis, direction, distance = release_path(run, "II", T, SEED_26_HEIGHT)
    assert axis == 1
    assert distance >= rho + PART_MARGIN
    bare = [(c, r, PART_MARGIN) for c, r, _ in wide]
    assert all(clearance(x, cy + direction * a, cy + direction * a, z, bare) > 0.0
               for a in [*steps, distance])
