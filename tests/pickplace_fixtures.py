"""Scenes for the pick-and-place tests: a world with the tips where alignment leaves them.

Tests may set up the world (that is the test's scene): both tips ``h0`` above the
substrate on the sphere's grasp line, each ``A_CP`` from its surface along x.
"""

from __future__ import annotations

import math
from pathlib import Path

from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.world import Sphere, World
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "config" / "rig.yaml"
SIM = ROOT / "config" / "sim.yaml"
RADIUS = 2.5e-6
H0 = 550e-9
GAP = 0.1e-6


ON_MAP = {"map_error": {"position": 0.0, "radius": 0.0}}
"""sim.yaml's truth at the protocol's map."""
NOMINAL = {**ON_MAP, "calibration_spread": 0.0}
"""sim.yaml's truth at the map and the constants at rig.yaml's: the worlds built here test
the grip's physics against nominal figures."""


def configs(sim_overrides: dict | None = None) -> tuple[RigConfig, SimConfig]:
    return load_model(RigConfig, RIG), load_model(SimConfig, SIM,
                                                  {**NOMINAL, **(sim_overrides or {})})


def section(radius: float = RADIUS, height: float = H0) -> float:
    """Half-width (m) of the sphere's horizontal section at ``height`` above the substrate."""
    return math.sqrt(radius * radius - (radius - height) ** 2)


def aligned_world(*, work: float = 0.07, seed: int = 0, offset_y: tuple[float, float] = (0, 0),
                  sim_overrides: dict | None = None, height: float = H0,
                  radius: float = RADIUS) -> World:
    """A sphere of ``radius`` at the sample origin and both tips beside it, as after alignII."""
    rig, sim = configs(sim_overrides)
    world = World(rig, sim, [Sphere("s1", [0.0, 0.0, radius], radius, work,
                                    model=sim.adhesion.model)], seed=seed)
    reach = section(radius, height) + GAP
    world.motorized.position[:] = [-reach, offset_y[0], height]
    world.motorized.setpoint[:] = world.motorized.position
    world.manual.position = [reach, offset_y[1], height]
    return world


def squeeze(world: World, depth: float, speed: float = 0.5e-6, dt: float = 1e-3) -> None:
    """Drive Tip II along −x by ``2·GAP + depth`` (the sphere rolls onto Tip I, then grips)."""
    travel = 2.0 * GAP + depth
    x = 0.0
    while x > -travel:
        x = max(-travel, x - speed * dt)
        world.piezotube.command(x, 0.0, 0.0)
        world.step(dt)
    for _ in range(20):
        world.step(dt)


def lift(world: World, height: float, speed: float = 0.5e-6, dt: float = 1e-3, record=None):
    """Move the nanostage (the substrate) down until the sphere is ``height`` up; log forces."""
    z = world.nanostage.setpoint[2]
    target = z - height
    step = speed * dt if height > 0 else -speed * dt
    while (z > target) if height > 0 else (z < target):
        z += -abs(step) if height > 0 else abs(step)
        world.nanostage.command(world.nanostage.setpoint[0], world.nanostage.setpoint[1], z)
        world.step(dt)
        if record is not None:
            record.append((world.t, -world.nanostage.position[2],
                           world.force["I"] + world.force["II"]))


PROTOCOL = """name: pick and place from the aligned grasp geometry
rig: {rig}
sim: {sim}
seed: {seed}
sim_overrides: {overrides}
scene:
  spheres:
    - {{id: s1, position: [0 um, 0 um], radius: 2.5 um}}
tasks:
  - {{kind: pick_place, sphere: s1, target: [12 um, 4 um], feedback: {feedback}{extra}}}
"""


def aligned_run(tmp_path, monkeypatch, *, feedback: str = "assist", seed: int = 1,
                sim_overrides: dict | None = None, k_z: float | None = None,
                transport_height: str | None = None):
    """A prepared run whose machine starts at ``grasp``, the tips placed as alignment leaves
    them (the task's ``k_z`` or ``transport_height`` as given), and the tips'
    frames registered in the sample frame as the alignments would.

    The alignments, which measure where the sphere is, are skipped, so the tips are placed
    on the map's sphere: the map is the truth here (``map_error`` 0 unless
    ``sim_overrides`` says otherwise); the sim's constants keep their calibration spread."""
    import json

    from dualtip.supervisor.run import RunOptions, prepare

    tmp_path.mkdir(parents=True, exist_ok=True)
    protocol = tmp_path / "pick.yaml"
    protocol.write_text(PROTOCOL.format(
        rig=RIG, sim=SIM, seed=seed, overrides=json.dumps({**ON_MAP, **(sim_overrides or {})}),
        feedback=feedback,
        extra=("" if k_z is None else f", k_z: {k_z}")
        + ("" if transport_height is None else f", transport_height: {transport_height}")))
    run = prepare(RunOptions(protocol=protocol, max_time=60.0))
    world = run.evaluator.world
    reach = section() + GAP
    world.motorized.position[:] = [-reach, 0.0, H0]
    world.motorized.setpoint[:] = world.motorized.position
    world.manual.position = [reach, 0.0, H0]
    context = run.supervisor.run.task
    free = world.sim.tapping.free_amplitude
    context.free_amplitude.update(I=free, II=free)
    context.grasp_line.update(I=0.0, II=0.0)
    context.frames.update(I=(-reach, 0.0), II=(reach, 0.0))  # what the alignments measure
    run.supervisor.machine.set_state("task1.grasp.squeeze", model=run.supervisor)
    return run
