"""Builds a simulated rig, handle, operator and clock from a protocol's scene, and the
evaluator that alone holds the run's truth."""

from __future__ import annotations

from pathlib import Path

from dualtip.plugins.composite.console import DeadmanConsole
from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.contacts import part, seat
from dualtip.plugins.sim.evaluator import SimEvaluator
from dualtip.plugins.sim.faults import FAULTS, inject
from dualtip.plugins.sim.handle import SimHandle
from dualtip.plugins.sim.microscope import Microscope
from dualtip.plugins.sim.operator import SimOperator, register
from dualtip.plugins.sim.rig import Controls, SimRig, VirtualClock
from dualtip.plugins.sim.streams import ADHESION, MAP_ERROR, MICROSCOPE, OPERATOR, seeded
from dualtip.plugins.sim.world import Sphere, World
from dualtip.supervisor.inputs.protocol import is_file
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.inputs.yaml_lines import InputError, locate
from dualtip.supervisor.registry import SetupRequest
from dualtip.supervisor.rig import Setup

__all__ = ["human_operator", "make_setup", "sim_config", "spheres_from_scene"]


def spheres_from_scene(scene, sim: SimConfig, rng, map_rng) -> list[Sphere]:
    """The true spheres of a scene: the protocol's map with ``sim.map_error`` drawn from
    ``map_rng``, W varying per sphere (drawn from ``rng``).

    Per sphere the true centre's x and y are the map's plus a normal error of σ =
    ``map_error.position`` each, the true radius the map's plus an error uniform within
    ``±map_error.radius``. A sphere the map gives no z rests on the substrate (z = its true
    radius); one with a z (resting on others) keeps it. With any error the truth is then
    made physical (``resolve``): spheres do not interpenetrate. Without error the truth is
    the map as written. Both streams draw the same numbers whatever the errors' sizes. A
    sphere named in ``sim.map_offsets`` lies that much further (x, y) off the map, one named
    in ``sim.map_radius_offsets`` is that much larger (a map wrong by a known amount, for
    tests).
    """
    error = sim.map_error
    spread = sim.adhesion.spread
    spheres, stacked = [], []
    for spec in scene.spheres:
        x, y, *rest = spec.position
        work = sim.adhesion.work * (1.0 + spread * float(rng.uniform(-1.0, 1.0)))
        dx, dy = (float(v) for v in map_rng.normal(0.0, 1.0, 2))
        radius = spec.radius + error.radius * float(map_rng.uniform(-1.0, 1.0))
        radius += sim.map_radius_offsets.get(spec.id, 0.0)
        ox, oy = sim.map_offsets.get(spec.id, (0.0, 0.0))
        x, y = x + error.position * dx + ox, y + error.position * dy + oy
        sphere = Sphere(spec.id, [x, y, rest[0] if rest else radius], radius, work,
                        model=sim.adhesion.model)
        spheres.append(sphere)
        if rest:
            stacked.append(sphere)
    if error.position or error.radius or sim.map_offsets or sim.map_radius_offsets:
        resolve(spheres, stacked)
    return spheres


def resolve(spheres: list[Sphere], stacked: list[Sphere]) -> None:
    """Make the true spheres physical: the ones on the substrate that interpenetrate are
    pushed apart along their line of centres (``contacts.part``); then each sphere of
    ``stacked`` (resting on others in the map), lowest first, settles onto the spheres under
    it at its true place (``contacts.seat``: set down into their pocket, or down to the
    substrate, as the scene was prepared).
    """
    part([s for s in spheres if s not in stacked])
    placed = [s for s in spheres if s not in stacked]
    for sphere in sorted(stacked, key=lambda s: s.centre[2]):
        seat(sphere, placed)
        placed.append(sphere)


def sim_config(request: SetupRequest) -> SimConfig:
    """``sim.yaml`` with the protocol's ``sim_overrides``; an error names where it was written
    (the protocol's ``sim`` key for a missing file, its line for an overridden key)."""
    overrides = request.options.get("sim_overrides") or None
    written_at = request.options.get("sim_overrides_at")
    path = Path(request.sim_path)
    if written_at is not None and not is_file(path):
        raise InputError(written_at.path, locate(("sim",), written_at.lines).line, "sim",
                         f"no such file: {path}")
    return load_model(SimConfig, path, overrides, overrides_at=written_at)


def check_request(rig: RigConfig, request: SetupRequest) -> None:
    """``make_setup.validate``: check the simulation configuration without building the rig
    (``map_offsets`` and ``map_radius_offsets`` must name spheres of the scene)."""
    sim = sim_config(request)
    known = {s.id for s in request.scene.spheres}
    for field, sphere in [*(("map_offsets", s) for s in sim.map_offsets),
                          *(("map_radius_offsets", s) for s in sim.map_radius_offsets)]:
        if sphere not in known:
            written_at = request.options.get("sim_overrides_at")
            key = (field, sphere)
            if written_at is not None:
                key = (*written_at.key, *key)
                where = written_at.path, locate(key, written_at.lines).line
            else:
                where = request.sim_path, None
            raise InputError(*where, ".".join(key), f"unknown sphere {sphere!r}; the scene "
                                                    f"has {', '.join(sorted(known))}")


def human_operator(desk, rig: RigConfig, tasks, *, assistant):
    """The person at the page's ``desk`` as the operator, on a surrogate of the rig's
    handle; the simulated ``assistant`` (its simulated handle is no longer the rig's) only
    jogs the tips in coarse positioning when the page asks, and the page's jogs move the
    coarse stages with the assistant's hand controls
    (``dualtip.supervisor.view.operator.HumanOperator``)."""
    from dualtip.supervisor.view.operator import HumanOperator, SurrogateHandle

    desk.alpha_d = rig.haptic.alpha_d
    handle = SurrogateHandle(rig.haptic.workspace, rig.haptic.force_limit)
    return HumanOperator(desk, handle, tasks, assistant=assistant, hands=assistant.controls)


def make_setup(rig: RigConfig, request: SetupRequest) -> tuple[Setup, SimEvaluator]:
    """The ``sim`` rig adapter: a seeded world, its operator and a virtual clock, and the
    evaluator of the run (the world's truth, handed back beside the ``Setup``, never in it).

    The operator gets the handle, the protocol as written (its tasks and its map of the
    scene), a microscope and the hand controls; none of them hands out the world.
    ``request.options["sim_faults"]``: ``(kind, at)`` pairs armed with
    ``dualtip.plugins.sim.faults.inject`` (``dualtip run --sim-fault KIND@TIME``).
    ``request.options["desk"]`` (``dualtip run --operator human``): a person operates from
    the page's desk (``human_operator``), the run held while no controlling page is
    connected (the dead-man's pause of ``DeadmanConsole``).
    """
    sim = sim_config(request)
    seed = request.seed
    spheres = spheres_from_scene(request.scene, sim, seeded(seed, ADHESION),
                                 seeded(seed, MAP_ERROR))
    world = World(rig, sim, spheres, seed=seed)
    handle = SimHandle(mass=sim.handle.mass, damping=sim.handle.damping,
                       workspace=rig.haptic.workspace, force_limit=rig.haptic.force_limit)
    register()
    scene = {s.id: {"position": tuple(s.position), "radius": s.radius}
             for s in request.scene.spheres}
    tasks = [task.model_dump() for task in request.options.get("tasks", ())]
    operator = SimOperator(
        handle=handle,
        microscope=Microscope(world, sim.microscope.sigma, seeded(seed, MICROSCOPE)),
        controls=Controls(world), tasks=tasks, scene=scene, habits=sim.operator,
        alpha_d=rig.haptic.alpha_d, rng=seeded(seed, OPERATOR),
    )
    haptic, console = handle, operator
    desk = request.options.get("desk")
    if desk is not None:  # --operator human: the person at the page operates
        operator = human_operator(desk, rig, tasks, assistant=operator)
        haptic, console = operator.handle, DeadmanConsole(operator, desk.engaged)
    clock = VirtualClock(world, operator, 1.0 / rig.rate)
    sim_rig = SimRig(world)
    for kind, at in request.options.get("sim_faults", ()):
        if kind not in FAULTS:
            raise InputError("--sim-fault", None, kind,
                             f"unknown fault kind; available: {', '.join(sorted(FAULTS))}")
        inject(sim_rig, kind, at)
    setup = Setup(rig=sim_rig, haptic=haptic, console=console, clock=clock)
    return setup, SimEvaluator(world)


make_setup.validate = check_request
