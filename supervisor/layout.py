"""Where the protocol has put the spheres so far: the scene, moved by the earlier tasks.

The supervisor plans with this (the researcher's map), never with the simulator's truth.
Sample frame, m, x–y only.
"""

from __future__ import annotations

import math

from .context import RunContext

__all__ = ["clearance", "planned", "sphere_start"]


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


def clearance(x: float, y0: float, y1: float, others) -> float:
    """Least x–y distance (m) from the segment ``x, y0 → y1`` to the surfaces of ``others``
    (``(x, y, radius)`` each), as seen from above; +inf without others."""
    low, high = min(y0, y1), max(y0, y1)
    least = math.inf
    for ox, oy, radius in others:
        dy = oy - min(max(oy, low), high)
        least = min(least, math.hypot(ox - x, dy) - radius)
    return least
