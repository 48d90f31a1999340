"""Sphere–sphere contacts: spheres do not interpenetrate; a free sphere rests in the lowest
place it can reach (a pocket of others, or the substrate).

Sample frame, m, z up, substrate at z = 0. Pure geometry on ``Sphere`` objects; the world
and the grip call it when a sphere is placed, dropped, pushed or carried. Sphere–sphere
adhesion (DMT, like sphere–substrate) keeps a sphere where it touches down: a sphere
released above others rolls into their pocket and stays; a first-layer sphere is not moved
by a neighbour pushed against it (its substrate contact and the pair's neck hold it).
"""

from __future__ import annotations

import math

__all__ = ["SETTLE_STEP", "resting_height", "separate", "settle"]

SETTLE_STEP = 5e-9
"""m: the descent per iteration of ``settle`` (the tolerance of the resting height)."""
_ITERATIONS = 20000


def resting_height(radius: float, x: float, y: float, others) -> float:
    """Centre height (m) at which a sphere of ``radius`` lowered vertically at ``(x, y)``
    first touches the substrate or one of ``others``."""
    height = radius
    for other in others:
        reach = radius + other.radius
        c = other.centre
        horizontal2 = (x - c[0]) ** 2 + (y - c[1]) ** 2
        if horizontal2 < reach * reach:
            height = max(height, c[2] + math.sqrt(reach * reach - horizontal2))
    return height


def separate(sphere, others, horizontal: bool = False) -> bool:
    """Move ``sphere`` out of every sphere of ``others`` it penetrates, along the line of
    centres (only in x–y when ``horizontal``); True if it moved."""
    c, moved = sphere.centre, False
    for other in others:
        o = other.centre
        reach = sphere.radius + other.radius
        dx, dy = c[0] - o[0], c[1] - o[1]
        dz = 0.0 if horizontal else c[2] - o[2]
        if horizontal and abs(c[2] - o[2]) >= reach:
            continue
        distance = math.sqrt(dx * dx + dy * dy + dz * dz)
        if horizontal:
            reach = math.sqrt(reach * reach - (c[2] - o[2]) ** 2)
        if distance >= reach or distance == 0.0:
            continue
        push = (reach - distance) / distance
        c[0] += dx * push
        c[1] += dy * push
        c[2] += dz * push
        moved = True
    return moved


def settle(sphere, others) -> None:
    """Let a free sphere come to rest: descend, sliding over the spheres it touches, until
    it sits on the substrate or can go no lower (a pocket of ``others``).

    Projected descent: each iteration lowers the centre by ``SETTLE_STEP`` and projects it
    out of the spheres it would penetrate (and above the substrate); it stops when an
    iteration no longer lowers it.
    """
    c, radius = sphere.centre, sphere.radius
    separate(sphere, others)
    for _ in range(_ITERATIONS):
        if c[2] <= radius:
            c[2] = radius
            separate(sphere, others, horizontal=True)
            return
        before = c[2]
        c[2] -= SETTLE_STEP
        for _ in range(4):
            if not separate(sphere, others):
                break
        if c[2] < radius:
            c[2] = radius
        if before - c[2] < 0.05 * SETTLE_STEP:
            return
