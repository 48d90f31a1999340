"""A task's target as a point: absolute, or relative to other spheres (``Touching``,
``Pocket``), resolved from where the spheres are.

``where`` maps sphere ids to ``((x, y, z), radius)`` (sample frame, m). The supervisor
resolves from its scene estimate when a task starts, ``dualtip validate`` from the protocol's
map, the simulator's evaluator from the truth at the end of the run (the target the sphere
should have reached given where the others really are).
"""

from __future__ import annotations

from collections.abc import Mapping

from dualtip.supervisor.estimation.layout import (
    pocket,
    support_height,
    touching_along,
    touching_one,
    touching_two,
)
from dualtip.supervisor.inputs.protocol import Pocket, Touching

__all__ = ["TargetError", "references", "resolve"]


class TargetError(ValueError):
    """A relative target that names spheres leaving no such point (the reason)."""


def references(target) -> tuple[str, ...]:
    """The sphere ids a target is written relative to (none for ``(x, y)``)."""
    return target.spheres if isinstance(target, Touching | Pocket) else ()


def resolve(task, where: Mapping[str, tuple]) -> tuple[float, float, float]:
    """The centre ``(x, y, z)`` (m) the task's sphere is to end at.

    ``(x, y)``: z is the sphere's radius on the substrate, or its resting height on the
    others for ``place_on: spheres``. ``Touching``, on the substrate: for a push, along +x
    from where the sphere is, the first touch; placed beside one sphere, at the angle;
    beside two, the point nearer where the sphere is now. ``Pocket``: where it rests on the
    three. Raises ``TargetError`` when no such point exists.
    """
    sphere = task.sphere
    position, radius = where[sphere]
    target = task.target
    if isinstance(target, Touching):
        return _touching(task, target, where, position, radius)
    if isinstance(target, Pocket):
        point = pocket([where[name] for name in target.spheres], radius)
        if point is None:
            raise TargetError(f"spheres {', '.join(target.spheres)} leave no pocket for "
                              f"sphere {sphere!r}")
        return point
    x, y = target
    z = radius
    if getattr(task, "place_on", "substrate") == "spheres":
        others = [value for name, value in where.items() if name != sphere]
        z = max(support_height(x, y, radius, others) or radius, radius)
    return x, y, z


def _touching(task, target: Touching, where, position, radius: float):
    named = [where[name] for name in target.spheres]
    if task.kind == "push":
        point = touching_along(position, radius, named, target.gap)
        reason = f"its line along +x passes clear of {' and '.join(target.spheres)}"
    elif target.angle is not None:
        point = touching_one(*named[0], radius, target.angle, target.gap)
        reason = f"it cannot touch {target.spheres[0]} from the substrate"
    elif len(named) == 2:
        point = touching_two(named[0], named[1], radius, position[:2], target.gap)
        reason = f"no point on the substrate touches both {' and '.join(target.spheres)}"
    else:
        raise TargetError("placed beside one sphere, a target needs an angle (angle: 240 deg)")
    if point is None:
        raise TargetError(reason)
    return point
