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

__all__ = ["SETTLE_STEP", "part", "resting_height", "separate", "settle"]

SETTLE_STEP = 5e-9
"""m: the descent per iteration of ``settle`` (the tolerance of the resting height)."""
_ITERATIONS = 20000
_TOUCH = 1e-9
"""m: a sphere this close to another counts as touching it (its contact constrains the
way down)."""
_PART_MARGIN = 1e-13
"""m: ``part`` leaves each parted pair this much further apart than touching (so rounding
cannot leave them interpenetrating)."""


def resting_height(radius: float, x: float, y: float, others) -> float:
    """Centre height (m) at which a sphere of ``radius`` lowered vertically at ``(x, y)``
    first touches the substrate or one of ``others``."""
    return support(radius, x, y, others)[0]


def support(radius: float, x: float, y: float, others) -> tuple[float, float]:
    """``resting_height`` and the vertical component of that first contact's normal.

    The normal's z is 1 on the substrate; on a sphere it is the cosine of the contact's
    angle from the vertical: near 0 when the contact is on the other sphere's side.
    """
    height, normal_z = radius, 1.0
    for other in others:
        reach = radius + other.radius
        c = other.centre
        horizontal2 = (x - c[0]) ** 2 + (y - c[1]) ** 2
        if horizontal2 < reach * reach:
            rise = math.sqrt(reach * reach - horizontal2)
            if c[2] + rise > height:
                height, normal_z = c[2] + rise, rise / reach
    return height, normal_z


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


def part(spheres, iterations: int = 10000) -> None:
    """Push apart the spheres of ``spheres``, all resting on the substrate, that
    interpenetrate: each such pair moves apart along its horizontal line of centres, half
    the overlap each, until no pair overlaps (coincident centres part along x).

    Two spheres on the substrate touch at the horizontal distance ``2·√(r_i·r_j)``.
    """
    for _ in range(iterations):
        moved = False
        for i, a in enumerate(spheres):
            for b in spheres[:i]:
                p, q = a.centre, b.centre
                dx, dy = p[0] - q[0], p[1] - q[1]
                need = 2.0 * math.sqrt(a.radius * b.radius)
                distance = math.hypot(dx, dy)
                if distance >= need:
                    continue
                if distance == 0.0:
                    dx, dy, distance = 1.0, 0.0, 1.0
                push = (0.5 * (need - distance) + _PART_MARGIN) / distance
                p[0] += dx * push
                p[1] += dy * push
                q[0] -= dx * push
                q[1] -= dy * push
                moved = True
        if not moved:
            return


def settle(sphere, others) -> None:
    """Let a free sphere come to rest: it slides down over the spheres it touches until it
    sits on the substrate or in a place it cannot leave downwards (a pocket of ``others``).

    Each iteration moves the centre by ``SETTLE_STEP`` along the steepest way down that the
    contacts allow (straight down, along one sphere's surface, or along the groove of two),
    then projects it out of any sphere it entered. It stops on the substrate, or when every
    way down is blocked (three supports, or balanced on top of one).

    An iteration is a function of the centre alone (``others`` stay put), so once a centre
    repeats exactly the sphere is in a cycle it will not leave (it rattles in a pocket):
    the centre the ``_ITERATIONS``-th iteration would reach is then taken from the cycle at
    once, bit for bit what running them all gives.
    """
    c, radius = sphere.centre, sphere.radius
    separate(sphere, others)
    seen: dict[tuple[float, float, float], int] = {}
    history: list[tuple[float, float, float]] = []
    for iteration in range(_ITERATIONS):
        state = (c[0], c[1], c[2])
        first = seen.setdefault(state, iteration)
        if first != iteration:
            c[0], c[1], c[2] = history[first + (_ITERATIONS - first) % (iteration - first)]
            return
        history.append(state)
        if c[2] <= radius:
            c[2] = radius
            separate(sphere, others, horizontal=True)
            return
        way = _way_down(sphere, others)
        if way is None:
            return
        for axis in range(3):
            c[axis] += SETTLE_STEP * way[axis]
        for _ in range(4):
            if not separate(sphere, others):
                break


def _way_down(sphere, others) -> list[float] | None:
    """Unit direction of steepest descent tangent to the touching spheres, or None."""
    c = sphere.centre
    normals = []
    for other in others:
        o = other.centre
        n = [c[0] - o[0], c[1] - o[1], c[2] - o[2]]
        distance = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        if 0.0 < distance <= sphere.radius + other.radius + _TOUCH:
            normals.append([v / distance for v in n])
    way = [0.0, 0.0, -1.0]
    basis: list[list[float]] = []
    for n in sorted(normals, key=lambda n: -n[2]):
        if _dot(way, n) >= 0.0:
            continue
        for b in basis:
            n = _minus(n, b, _dot(n, b))
        size = math.sqrt(_dot(n, n))
        if size < 1e-9:
            return None
        n = [v / size for v in n]
        basis.append(n)
        way = _minus(way, n, _dot(way, n))
    size = math.sqrt(_dot(way, way))
    if size < 1e-6 or way[2] > -1e-6 or any(_dot(way, n) < -1e-9 for n in normals):
        return None
    return [v / size for v in way]


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _minus(a, b, k: float) -> list[float]:
    return [a[0] - k * b[0], a[1] - k * b[1], a[2] - k * b[2]]
