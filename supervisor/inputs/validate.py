"""Checks that a schema-valid protocol describes a possible plan, each error located.

``plan_errors`` needs only the protocol and the rig configuration (``load_protocol`` runs it,
so ``dualtip run`` refuses an impossible plan before ticking); ``registry_errors`` needs the
plugin registry; ``check_request`` asks the rig adapter to check what it would load (the
``sim`` adapter validates ``sim.yaml`` with the protocol's ``sim_overrides``) without
building anything. ``dualtip validate`` runs all three.

Geometry (sample frame, m): a sphere written without z rests on the substrate (z = radius).
Every sphere lies where the coarse stages can bring both tips (``±travel/2`` of the
motorized and the manual stage in x and y). Two spheres overlap when their centres are
closer than the sum of their radii less ``CONTACT_TOLERANCE``; a sphere touches a surface
when it is within that tolerance of it. The sample moves under fixed tips, so a task's
displacement (target − where the sphere is when the task starts) must lie within
±travel/2 of the nanostage in x and y.

These checks are about the map: each task's target is resolved (``targets.resolve``) from
the map moved by the earlier tasks' targets. The run plans from its scene estimate instead,
resolving relative targets again when each task starts.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import math
from collections.abc import Iterator
from pathlib import Path

from dualtip.supervisor.estimation.layout import support_height
from dualtip.supervisor.estimation.targets import TargetError, references, resolve
from dualtip.supervisor.hookspecs import PROJECT
from dualtip.supervisor.inputs.protocol import Pocket, Touching
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.inputs.yaml_lines import InputError, InputErrors, LineMap, locate
from dualtip.supervisor.machine.groups import task_groups
from dualtip.supervisor.registry import is_plugin_file

__all__ = [
    "CONTACT_TOLERANCE",
    "PlanError",
    "check_request",
    "estimator_errors",
    "plan_errors",
    "plugin_errors",
    "plugin_sources",
    "registry_errors",
]

CONTACT_TOLERANCE = 50e-9
"""Gap or overlap (m) still counted as touching: small against a 2–3 µm radius."""

AXES = ("x", "y", "z")
UM = 1e6


class PlanError(InputErrors):
    """The errors of an impossible plan, all at once; ``str()`` gives one line per error."""


class _Report:
    """Collects errors located by key path in one protocol file."""

    def __init__(self, path: Path, lines: LineMap):
        self.path, self.lines = path, lines
        self.errors: list[InputError] = []

    def add(self, key: tuple, message: str) -> None:
        where = locate(key, self.lines)
        self.errors.append(InputError(self.path, where.line, where.key, message))


def _centre(sphere) -> tuple[float, float, float]:
    x, y, *rest = sphere.position
    return x, y, rest[0] if rest else sphere.radius


def _distance(a, b) -> float:
    return math.dist(a, b)


def _reach(rig: RigConfig) -> tuple[float, float]:
    """Half-range (m) in x and y over which both tips can be brought above a sphere: the
    coarse stages carrying Tip I (motorized) and Tip II (manual) both reach it."""
    stages = rig.stages
    return tuple(min(stages.motorized.travel[axis], stages.manual.travel[axis]) / 2.0
                 for axis in (0, 1))


def _check_reach(report: _Report, scene, rig: RigConfig) -> None:
    reach = _reach(rig)
    for index, sphere in enumerate(scene.spheres):
        for axis in (0, 1):
            if abs(sphere.position[axis]) > reach[axis]:
                report.add(("scene", "spheres", index, "position", axis),
                           f"sphere {sphere.id!r} lies {sphere.position[axis] * UM:+.3g} µm "
                           f"from the centre in {AXES[axis]}; the coarse stages bring both "
                           f"tips within ±{reach[axis] * UM:.3g} µm")


def _check_scene(report: _Report, scene) -> None:
    seen: dict[str, int] = {}
    spheres = scene.spheres
    for index, sphere in enumerate(spheres):
        if sphere.id in seen:
            first = seen[sphere.id]
            report.add(("scene", "spheres", index, "id"),
                       f"sphere id {sphere.id!r} is already used by scene.spheres.{first}")
        seen.setdefault(sphere.id, index)
    for j, sphere in enumerate(spheres):
        centre = _centre(sphere)
        for i in range(j):
            other = spheres[i]
            gap = _distance(centre, _centre(other)) - sphere.radius - other.radius
            if gap < -CONTACT_TOLERANCE:
                report.add(("scene", "spheres", j, "position"),
                           f"sphere {sphere.id!r} overlaps sphere {other.id!r} by "
                           f"{-gap * UM:.3g} µm")
        if len(sphere.position) == 3:
            _check_resting(report, j, sphere, centre, spheres)


def _check_resting(report: _Report, index: int, sphere, centre, spheres) -> None:
    height = centre[2] - sphere.radius
    key = ("scene", "spheres", index, "position")
    if height < -CONTACT_TOLERANCE:
        report.add(key, f"sphere {sphere.id!r} is {-height * UM:.3g} µm below the substrate "
                        "(z must be at least its radius)")
        return
    if height <= CONTACT_TOLERANCE:
        return
    for other in spheres:
        below = _centre(other)
        if other is not sphere and below[2] < centre[2]:
            gap = _distance(centre, below) - sphere.radius - other.radius
            if abs(gap) <= CONTACT_TOLERANCE:
                return
    report.add(key, f"sphere {sphere.id!r} floats {height * UM:.3g} µm above the substrate and "
                    "rests on no other sphere")


def _reference_keys(task, index: int) -> list[tuple]:
    """The key path of each sphere id a relative target names, in order."""
    target, at = task.target, ("tasks", index, "target")
    if isinstance(target, Pocket):
        return [(*at, "pocket", j) for j in range(len(target.pocket))]
    if isinstance(target.touching, str):
        return [(*at, "touching")]
    return [(*at, "touching", j) for j in range(len(target.touching))]


def _check_references(report: _Report, index: int, task, where) -> bool:
    """A relative target names known spheres, each once, never its own; True if it does."""
    names = references(task.target)
    if not names:
        return True
    known = ", ".join(where)
    good = True
    for j, (name, key) in enumerate(zip(names, _reference_keys(task, index), strict=True)):
        if name == task.sphere:
            report.add(key, f"the target of sphere {name!r} cannot be relative to itself")
        elif name not in where:
            report.add(key, f"unknown sphere {name!r} in the target; the scene has {known}")
        elif name in names[:j]:
            report.add(key, f"sphere {name!r} is named twice in the target")
        else:
            continue
        good = False
    target, at = task.target, ("tasks", index, "target")
    if isinstance(target, Touching):
        if task.kind == "push" and target.angle is not None:
            report.add((*at, "angle"), "a push moves its sphere along +x on its own line: "
                                       "its target touches where that line meets, no angle")
            good = False
        elif task.kind != "push" and len(names) == 1 and target.angle is None:
            report.add((*at, "touching"), "placed beside one sphere, a target needs an angle "
                                          "(e.g. angle: 240 deg)")
            good = False
        if getattr(task, "place_on", "substrate") == "spheres":
            report.add(("tasks", index, "place_on"),
                       "a touching target lies on the substrate: place_on: spheres needs "
                       "[x, y] or a pocket")
            good = False
    return good


def _check_tasks(report: _Report, protocol, rig: RigConfig) -> None:
    scene = protocol.scene
    where = {s.id: (_centre(s), s.radius) for s in scene.spheres}
    known = ", ".join(where) or "none"
    half = rig.stages.nanostage.travel[0] / 2.0, rig.stages.nanostage.travel[1] / 2.0
    for index, task in enumerate(protocol.tasks):
        if task.sphere not in where:
            report.add(("tasks", index, "sphere"),
                       f"unknown sphere {task.sphere!r}; the scene has {known}")
            continue
        if not _check_references(report, index, task, where):
            continue
        relative = bool(references(task.target))
        start, radius = where[task.sphere]
        if getattr(task, "place_on", "substrate") == "spheres" and not relative:
            others = [value for name, value in where.items() if name != task.sphere]
            if support_height(*task.target, radius, others) is None:
                report.add(("tasks", index, "place_on"),
                           f"no sphere lies under target {_um(task.target)} to place "
                           f"{task.sphere!r} on")
                continue
        try:
            final = resolve(task, where)
        except TargetError as error:
            report.add(("tasks", index, "target"), f"{error} (on the map)")
            continue
        unreachable = False
        for axis in (0, 1):
            shift = final[axis] - start[axis]
            if abs(shift) > half[axis]:
                report.add(("tasks", index, "target") + (() if relative else (axis,)),
                           f"target is {shift * UM:+.3g} µm from where sphere {task.sphere!r} "
                           f"starts in {AXES[axis]}; the nanostage reaches "
                           f"±{half[axis] * UM:.3g} µm")
                unreachable = True
        if unreachable:  # the later tasks are checked with the sphere where it starts
            continue
        if task.kind == "push":
            _check_push(report, index, task, start, final)
        for name, (centre, other_radius) in where.items():
            if name == task.sphere:
                continue
            gap = _distance(final, centre) - radius - other_radius
            if gap < -CONTACT_TOLERANCE:
                report.add(("tasks", index, "target"),
                           f"sphere {task.sphere!r} at {_um(final)} would overlap "
                           f"sphere {name!r} by {-gap * UM:.3g} µm")
        where[task.sphere] = (final, radius)


def _check_push(report: _Report, index: int, task, start, final) -> None:
    """Tip I pushes from −x: a push moves its sphere towards +x, along its own y."""
    dx, dy = final[0] - start[0], final[1] - start[1]
    if dx <= 0.0 or abs(dy) > CONTACT_TOLERANCE:
        report.add(("tasks", index, "target"),
                   f"a push moves sphere {task.sphere!r} towards +x (Tip I pushes from −x): "
                   f"the target must lie at +x of where it starts, at the same y; it is "
                   f"{dx * UM:+.3g} µm in x and {dy * UM:+.3g} µm in y away")


def _um(xy) -> str:
    return f"({xy[0] * UM:.3g}, {xy[1] * UM:.3g}) µm"


def _coupling_keys(task) -> Iterator[tuple[str, str, str, str, str]]:
    for key, name in task.couplings.items():
        group, _, rest = key.partition(".")
        leaf, _, axis = rest.partition(".")
        yield key, name, group, leaf, axis


def _leaf_error(task, registry, group: str, leaf: str, form: str) -> str | None:
    """Why ``group.leaf`` names no leaf of ``task``'s phase groups, or None."""
    groups = task_groups(task)
    if group not in groups:
        return (f"no group {group!r} in a {task.kind} task; its groups: {', '.join(groups)} "
                f"(write {form})")
    provided = registry.provided["phase_groups"].get(group)
    if provided is None:
        return None  # reported once, by _check_groups
    leaves = [spec.name for spec in provided.factory.leaves]
    if leaf not in leaves:
        return (f"no leaf {leaf!r} in group {group!r}; its leaves: {', '.join(leaves)} "
                f"(write {form})")
    return None


def _unknown(registry, kind: str, name: str) -> str | None:
    """``unknown coupling 'x'; available: …`` when no plugin provides ``name``, else None."""
    available = registry.names(kind)
    if name in available:
        return None
    label = kind[:-1].replace("_", " ")
    return f"unknown {label} {name!r}; available: {', '.join(available) or 'none'}"


def _check_couplings(report: _Report, index: int, task, registry) -> None:
    for key, name, group, leaf, axis in _coupling_keys(task):
        where = ("tasks", index, "couplings", key)
        problem = _leaf_error(task, registry, group, leaf, "GROUP.LEAF.AXIS")
        if problem is None and axis not in AXES:
            problem = f"axis {axis!r} is not one of x, y, z (write GROUP.LEAF.AXIS)"
        if problem is not None:
            report.add(where, problem)
        if (unknown := _unknown(registry, "couplings", name)) is not None:
            report.add(where, unknown)


def _check_detectors(report: _Report, index: int, task, registry) -> None:
    for key, names in task.detectors.items():
        group, _, leaf = key.partition(".")
        where = ("tasks", index, "detectors", key)
        problem = _leaf_error(task, registry, group, leaf, "GROUP.LEAF")
        if problem is not None:
            report.add(where, problem)
            continue
        provided = registry.provided["phase_groups"].get(group)
        own = provided.factory.leaf(leaf).detectors if provided is not None else ()
        for position, name in enumerate(names):
            if (unknown := _unknown(registry, "detectors", name)) is not None:
                report.add((*where, position), unknown)
            elif name in own or name in names[:position]:
                report.add((*where, position),
                           f"detector {name!r} is already active in {key}")


def _check_groups(report: _Report, protocol, registry, reported: set) -> None:
    """Every phase group a task expands to, and every coupling, detector and automation
    its leaves name, must be provided by a plugin (one that is loaded and not disabled).
    Each missing name is reported once, at the first task that needs it."""
    for index, task in enumerate(protocol.tasks):
        feedback = getattr(task, "feedback", "")
        for group in task_groups(task):
            provided = registry.provided["phase_groups"].get(group)
            needs: list[tuple[str, str, str]] = []
            if provided is None:
                needs.append(("phase_groups", group, f"a {task.kind} task"))
            else:
                for spec in provided.factory.leaves:
                    used = f"leaf {group}.{spec.name}"
                    needs.extend(("couplings", name.format(feedback=feedback), used)
                                 for _, name in spec.couplings)
                    needs.extend(("detectors", name, used) for name in spec.detectors)
                    if spec.automation:
                        needs.append(("automations", spec.automation, used))
            for kind, name, user in needs:
                available = registry.names(kind)
                if (kind, name) in reported or name in available:
                    continue
                reported.add((kind, name))
                report.add(("tasks", index, "kind"),
                           f"{user} uses {kind[:-1].replace('_', ' ')} {name!r}, which no "
                           f"plugin provides (is its plugin disabled?); available: "
                           f"{', '.join(available) or 'none'}")


def plan_errors(path: Path, protocol, lines: LineMap, rig: RigConfig) -> list[InputError]:
    """Everything impossible in the scene and the tasks, in file order of discovery."""
    report = _Report(path, lines)
    _check_reach(report, protocol.scene, rig)
    if report.errors:
        return report.errors
    _check_scene(report, protocol.scene)
    _check_tasks(report, protocol, rig)
    return report.errors


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def plugin_sources(loaded) -> list[str]:
    """The protocol's plugin modules, a ``.py`` file's path made absolute (a relative one
    is relative to the protocol file, like its ``rig`` and ``sim``)."""
    base = loaded.path.parent
    return [str((base / entry).resolve()) if is_plugin_file(entry) else entry
            for entry in loaded.protocol.plugin_modules]


def plugin_errors(loaded, also_loaded: tuple[str, ...] = ()) -> list[InputError]:
    """Modules (or files) of the protocol's ``plugins`` list that cannot be found, and names
    in its ``plugins.disable`` that are no plugin (an entry point, one of its modules or
    ``also_loaded``, the ``--plugin`` modules)."""
    report = _Report(loaded.path, loaded.lines)
    protocol = loaded.protocol
    known = {ep.name for ep in importlib.metadata.entry_points(group=PROJECT)}
    known.update(protocol.plugin_modules, also_loaded)
    for index, name in enumerate(protocol.disabled_plugins):
        if name not in known:
            report.add(("plugins", "disable", index), f"cannot disable plugin {name!r}: no "
                       f"such plugin; known: {', '.join(sorted(known))}")
    key = ("plugins",) if isinstance(protocol.plugins, list) else ("plugins", "load")
    for index, (entry, source) in enumerate(zip(protocol.plugin_modules,
                                                plugin_sources(loaded), strict=True)):
        if is_plugin_file(entry) and not Path(source).is_file():
            report.add((*key, index), f"no plugin file {source}")
        elif not is_plugin_file(entry) and not _importable(entry):
            report.add((*key, index), f"no plugin module {entry!r} can be imported")
    return report.errors


def registry_errors(loaded, registry) -> list[InputError]:
    """What the protocol names that no loaded plugin provides: the phase groups its tasks
    expand to and the couplings, detectors and automations of their leaves, and the tasks'
    ``couplings`` (``GROUP.LEAF.AXIS``) and ``detectors`` (``GROUP.LEAF``) overrides — a key
    naming no leaf of the task's groups, or a name no plugin provides."""
    report = _Report(loaded.path, loaded.lines)
    _check_groups(report, loaded.protocol, registry, set())
    for index, task in enumerate(loaded.protocol.tasks):
        _check_couplings(report, index, task, registry)
        _check_detectors(report, index, task, registry)
    return report.errors


def estimator_errors(loaded, registry) -> list[InputError]:
    """A task's ``estimator`` (or, for a task without one, the rig's ``guide.estimator``)
    that no plugin provides."""
    report = _Report(loaded.path, loaded.lines)
    available = registry.names("estimators")
    for index, task in enumerate(loaded.protocol.tasks):
        name = task.estimator or loaded.rig.guide.estimator
        if name not in available:
            whose = "" if task.estimator else " (the rig's guide.estimator)"
            report.add(("tasks", index, "estimator"), f"unknown estimator {name!r}{whose}; "
                       f"available: {', '.join(available) or 'none'}")
    return report.errors


def check_request(factory, rig: RigConfig, request) -> None:
    """Let the rig adapter check ``request`` if it can (its optional ``validate`` attribute,
    called as ``validate(rig, request)``, raises ``InputError``)."""
    validate = getattr(factory, "validate", None)
    if validate is not None:
        validate(rig, request)
