"""How uncertain a relative target is: the scene estimate's σ propagated through
``targets.resolve``.

A target written relative to other spheres (``Touching``, ``Pocket``) is where the estimated
spheres leave it; each estimated centre and radius has its σ, so the target has one too.
Propagated to first order by central differences: each figure the target depends on (the
task's sphere and the spheres it names: x, y and the radius) is moved by ± its σ and the
target resolved again; the shifts add in quadrature. A sphere resting on the substrate has
its centre at its radius's height, so its z moves with its radius. Computed once, when a
task needs it (a push's bound past its target), never on a tick.
"""

from __future__ import annotations

import math

from dualtip.supervisor.estimation.targets import TargetError, references, resolve

__all__ = ["target_sigma"]


def target_sigma(task, scene, t: float, axis: int = 0) -> float:
    """σ (m) of coordinate ``axis`` (0 x, 1 y, 2 z) of ``task``'s target resolved from
    ``scene`` (a ``SceneEstimate``) at time ``t`` (s); 0 for an absolute target. A figure
    whose ± σ leaves no target on one side is differenced one-sided; on neither, skipped."""
    named = references(task.target)
    if not named:
        return 0.0
    where = scene.resting()
    try:
        nominal = resolve(task, where)[axis]
    except TargetError:
        return 0.0
    total = 0.0
    for name in (task.sphere, *named):
        sx, sy, _ = scene.sigma(name, t)
        for figure, sigma in ((0, sx), (1, sy), (3, scene.radius_sigma(name))):
            total += _shift(task, where, nominal, name, figure, sigma, axis) ** 2
    return math.sqrt(total)


def _shift(task, where, nominal: float, name: str, figure: int, sigma: float,
           axis: int) -> float:
    """Half the change of the target's ``axis`` from its ``nominal`` value (m) as figure
    ``figure`` (0 x, 1 y, 3 the radius with its z) of sphere ``name`` goes from −σ to +σ
    (m)."""
    ends = []
    for sign in (-1.0, 1.0):
        moved = dict(where)
        moved[name] = _moved(where[name], figure, sign * sigma)
        try:
            ends.append(resolve(task, moved)[axis])
        except TargetError:
            continue
    if len(ends) == 2:
        return 0.5 * (ends[1] - ends[0])
    return ends[0] - nominal if ends else 0.0


def _moved(entry, figure: int, delta: float):
    (x, y, z), radius = entry
    if figure == 0:
        return (x + delta, y, z), radius
    if figure == 1:
        return (x, y + delta, z), radius
    return (x, y, z + delta), radius + delta
