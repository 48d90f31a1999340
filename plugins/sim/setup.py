"""Builds a simulated rig, handle, operator and clock from a protocol's scene."""

from __future__ import annotations

from pathlib import Path

from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.faults import FAULTS, inject
from dualtip.plugins.sim.handle import SimHandle
from dualtip.plugins.sim.microscope import Microscope
from dualtip.plugins.sim.operator import SimOperator, register
from dualtip.plugins.sim.rig import Controls, SimRig, VirtualClock, seeded
from dualtip.plugins.sim.world import Sphere, World
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.inputs.yaml_lines import InputError, locate
from dualtip.supervisor.registry import SetupRequest
from dualtip.supervisor.rig import Setup

__all__ = ["make_setup", "sim_config", "spheres_from_scene"]


def spheres_from_scene(scene, sim: SimConfig, rng) -> list[Sphere]:
    """Spheres of the scene; one without z rests on the substrate; W varies per sphere.

    A sphere named in ``sim.map_offsets`` lies that far (x, y) off the map's centre.
    """
    spheres = []
    spread = sim.adhesion.spread
    for spec in scene.spheres:
        x, y, *rest = spec.position
        z = rest[0] if rest else spec.radius
        dx, dy = sim.map_offsets.get(spec.id, (0.0, 0.0))
        x, y = x + dx, y + dy
        work = sim.adhesion.work * (1.0 + spread * float(rng.uniform(-1.0, 1.0)))
        spheres.append(Sphere(spec.id, [x, y, z], spec.radius, work))
    return spheres


def sim_config(request: SetupRequest) -> SimConfig:
    """``sim.yaml`` with the protocol's ``sim_overrides``; an error names where it was written
    (the protocol's ``sim`` key for a missing file, its line for an overridden key)."""
    overrides = request.options.get("sim_overrides") or None
    written_at = request.options.get("sim_overrides_at")
    path = Path(request.sim_path)
    if written_at is not None and not path.is_file():
        raise InputError(written_at.path, written_at.lines.get(("sim",)), "sim",
                         f"no such file: {path}")
    return load_model(SimConfig, path, overrides, overrides_at=written_at)


def check_request(rig: RigConfig, request: SetupRequest) -> None:
    """``make_setup.validate``: check the simulation configuration without building the rig
    (``map_offsets`` must name spheres of the scene)."""
    sim = sim_config(request)
    known = {s.id for s in request.scene.spheres}
    for sphere in sim.map_offsets:
        if sphere not in known:
            written_at = request.options.get("sim_overrides_at")
            key = ("map_offsets", sphere)
            if written_at is not None:
                key = (*written_at.key, *key)
                where = written_at.path, locate(key, written_at.lines).line
            else:
                where = request.sim_path, None
            raise InputError(*where, ".".join(key), f"unknown sphere {sphere!r}; the scene "
                                                    f"has {', '.join(sorted(known))}")


def make_setup(rig: RigConfig, request: SetupRequest) -> Setup:
    """The ``sim`` rig adapter: a seeded world, its operator and a virtual clock.

    ``request.options["sim_faults"]``: ``(kind, at)`` pairs armed with
    ``dualtip.plugins.sim.faults.inject`` (``dualtip run --sim-fault KIND@TIME``).
    """
    sim = sim_config(request)
    seed = request.seed
    world = World(rig, sim, spheres_from_scene(request.scene, sim, seeded(seed, 1)),
                  seed=seed)
    handle = SimHandle(mass=sim.handle.mass, damping=sim.handle.damping,
                       workspace=rig.haptic.workspace, force_limit=rig.haptic.force_limit)
    register()
    scene = {s.id: {"position": s.position, "radius": s.radius} for s in request.scene.spheres}
    tasks = [task.model_dump() for task in request.options.get("tasks", ())]
    operator = SimOperator(
        handle=handle, microscope=Microscope(world, sim.microscope.sigma, seeded(seed, 2)),
        controls=Controls(world), tasks=tasks, scene=scene, habits=sim.operator,
        alpha_d=rig.haptic.alpha_d, rng=seeded(seed, 3),
    )
    operator.witness = world.witness
    clock = VirtualClock(world, operator, 1.0 / rig.rate)
    sim_rig = SimRig(world)
    for kind, at in request.options.get("sim_faults", ()):
        if kind not in FAULTS:
            raise InputError("--sim-fault", None, kind,
                             f"unknown fault kind; available: {', '.join(sorted(FAULTS))}")
        inject(sim_rig, kind, at)
    return Setup(rig=sim_rig, haptic=handle, console=operator, clock=clock, truth=world)


make_setup.validate = check_request
