"""Checks that a schema-valid protocol describes a possible plan, each error located.

``plan_errors`` needs only the protocol and the rig configuration (``load_protocol`` runs it,
so ``dualtip run`` refuses an impossible plan before ticking); ``coupling_errors`` needs the
plugin registry; ``check_request`` asks the rig adapter to check what it would load (the
``sim`` adapter validates ``sim.yaml`` with the protocol's ``sim_overrides``) without
building anything. ``dualtip validate`` runs all three.

Geometry (sample frame, m): a sphere written without z rests on the substrate (z = radius).
Two spheres overlap when their centres are closer than the sum of their radii less
``CONTACT_TOLERANCE``; a sphere touches a surface when it is within that tolerance of it.
The sample moves under fixed tips, so a task's displacement (target − where the sphere is
when the task starts) must lie within ±travel/2 of the nanostage in x and y.

These checks are about the map: each task's target is resolved (``targets.resolve``) from
the map moved by the earlier tasks' targets. The run plans from its scene estimate instead,
resolving relative targets again when each task starts.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Iterator
from pathlib import Path

from dualtip.supervisor.estimation.layout import support_height
from dualtip.supervisor.estimation.targets import TargetError, references, resolve
from dualtip.supervisor.inputs.protocol import Pocket, Touching
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.inputs.yaml_lines import InputError, LineMap, locate
from dualtip.supervisor.machine.groups import TASK_GROUPS

__all__ = [
    "CONTACT_TOLERANCE",
    "PlanError",
    "check_request",
    "coupling_errors",
    "plan_errors",
    "plugin_errors",
]

CONTACT_TOLERANCE = 50e-9
"""Gap or overlap (m) still counted as touching: small against a 2–3 µm radius."""

AXES = ("x", "y", "z")
UM = 1e6


class PlanError(InputError):
    """Several located errors at once; ``str()`` gives one line per error."""

    def __init__(self, errors: list[InputError]):
        first = errors[0]
        super().__init__(first.path, first.line, first.key, first.message)
        self.errors = errors

    def __str__(self) -> str:
        return "\n".join(str(error) for error in self.errors)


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
        for axis in (0, 1):
            shift = final[axis] - start[axis]
            if abs(shift) > half[axis]:
                report.add(("tasks", index, "target") + (() if relative else (axis,)),
                           f"target is {shift * UM:+.3g} µm from where sphere {task.sphere!r} "
                           f"starts in {AXES[axis]}; the nanostage reaches "
                           f"±{half[axis] * UM:.3g} µm")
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


def _check_coupling_keys(report: _Report, index: int, task, registry) -> None:
    groups = TASK_GROUPS[task.kind]
    for key, _, group, leaf, axis in _coupling_keys(task):
        where = ("tasks", index, "couplings", key)
        if group not in groups:
            report.add(where, f"no group {group!r} in a {task.kind} task; its groups: "
                              f"{', '.join(groups)} (write GROUP.LEAF.AXIS)")
        elif leaf not in (leaves := [spec.name for spec in
                                     registry.get("phase_groups", group).leaves]):
            report.add(where, f"no leaf {leaf!r} in group {group!r}; its leaves: "
                              f"{', '.join(leaves)} (write GROUP.LEAF.AXIS)")
        elif axis not in AXES:
            report.add(where, f"axis {axis!r} is not one of x, y, z (write GROUP.LEAF.AXIS)")


def plan_errors(path: Path, protocol, lines: LineMap, rig: RigConfig) -> list[InputError]:
    """Everything impossible in the scene and the tasks, in file order of discovery."""
    report = _Report(path, lines)
    _check_scene(report, protocol.scene)
    _check_tasks(report, protocol, rig)
    return report.errors


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def plugin_errors(loaded) -> list[InputError]:
    """Modules of the protocol's ``plugins`` list that cannot be found."""
    report = _Report(loaded.path, loaded.lines)
    protocol = loaded.protocol
    key = ("plugins",) if isinstance(protocol.plugins, list) else ("plugins", "load")
    for index, module in enumerate(protocol.plugin_modules):
        if not _importable(module):
            report.add((*key, index), f"no plugin module {module!r} can be imported")
    return report.errors


def coupling_errors(loaded, registry) -> list[InputError]:
    """The tasks' ``couplings`` overrides: a ``GROUP.LEAF.AXIS`` key that names no leaf of
    the task's phase groups, or a coupling name that no plugin provides."""
    report = _Report(loaded.path, loaded.lines)
    available = registry.names("couplings")
    for index, task in enumerate(loaded.protocol.tasks):
        _check_coupling_keys(report, index, task, registry)
        for key, name, *_ in _coupling_keys(task):
            if name not in available:
                report.add(("tasks", index, "couplings", key),
                           f"unknown coupling {name!r}; available: "
                           f"{', '.join(available) or 'none'}")
    return report.errors


def check_request(factory, rig: RigConfig, request) -> None:
    """Let the rig adapter check ``request`` if it can (its optional ``validate`` attribute,
    called as ``validate(rig, request)``, raises ``InputError``)."""
    validate = getattr(factory, "validate", None)
    if validate is not None:
        validate(rig, request)
