"""Builds a simulated rig, handle, operator and clock from a protocol's scene."""

from __future__ import annotations

from supervisor.config import RigConfig, load_model
from supervisor.registry import SetupRequest
from supervisor.rig import Setup

from .config import SimConfig
from .handle import SimHandle
from .microscope import Microscope
from .operator import SimOperator, register
from .rig import Controls, SimRig, VirtualClock, seeded
from .world import Sphere, World

__all__ = ["make_setup", "spheres_from_scene"]


def spheres_from_scene(scene, sim: SimConfig, rng) -> list[Sphere]:
    """Spheres of the scene; one without z rests on the substrate; W varies per sphere."""
    spheres = []
    spread = sim.adhesion.spread
    for spec in scene.spheres:
        x, y, *rest = spec.position
        z = rest[0] if rest else spec.radius
        work = sim.adhesion.work * (1.0 + spread * float(rng.uniform(-1.0, 1.0)))
        spheres.append(Sphere(spec.id, [x, y, z], spec.radius, work))
    return spheres


def make_setup(rig: RigConfig, request: SetupRequest) -> Setup:
    """The ``sim`` rig adapter: a seeded world, its operator and a virtual clock."""
    overrides = request.options.get("sim_overrides") or None
    sim = load_model(SimConfig, request.sim_path, overrides)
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
    return Setup(rig=SimRig(world), haptic=handle, console=operator, clock=clock, truth=world)
