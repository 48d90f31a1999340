"""Where the protocol has put the spheres so far: the scene, moved by the earlier tasks.

The supervisor plans with this (the researcher's map), never with the simulator's truth.
Sample frame, m, x–y only.
"""

from __future__ import annotations

import math

from dualtip.supervisor.tick.context import RunContext

__all__ = ["clearance", "planned", "sphere_start", "support_height"]


def planned(run: RunContext) -> dict[str, tuple[float, float, float]]:
    """Sphere id → ``(x, y, radius)`` at the start of the current task."""
    where = {s.id: (s.position[0], s.position[1], s.radius) for s in run.scene.spheres}
    for context in run.tasks[:run.current]:
        task = context.task
        where[task.sphere] = (task.target[0], task.target[1], where[task.sphere][2])
    return where


def sphere_start(run: RunContext) -> tuple[float, float]:
    """Where the current task's sphere starts (m): see ``planned``."""
    x, y, _ = planned(run)[run.task.task.sphere]
    return x, y


def support_height(x: float, y: float, radius: float, others) -> float | None:
    """Centre height (m) of a sphere of ``radius`` set down at ``(x, y)`` on top of
    ``others`` (``((cx, cy, cz), radius)`` each), or None when none of them lies under it."""
    best = None
    for centre, other in others:
        reach = radius + other
        horizontal = math.hypot(x - centre[0], y - centre[1])
        if horizontal < reach:
            z = centre[2] + math.sqrt(reach * reach - horizontal * horizontal)
            best = z if best is None else max(best, z)
    return best


def clearance(x: float, y0: float, y1: float, z: float, others) -> float:
    """Least distance (m) from the segment ``(x, y0, z) → (x, y1, z)`` to the surfaces of
    ``others`` (``(x, y, radius)`` each, resting on the substrate); +inf without others."""
    low, high = min(y0, y1), max(y0, y1)
    least = math.inf
    for ox, oy, radius in others:
        dy = oy - min(max(oy, low), high)
        least = min(least, math.sqrt((ox - x) ** 2 + dy * dy + (radius - z) ** 2) - radius)
    return least
