"""Geometry of spheres on the substrate and on each other: resting heights, clearances,
the points where a sphere touches others.

Pure functions of positions: the supervisor applies them to its scene estimate, ``dualtip
validate`` to the protocol's map, the simulator's evaluator to the truth. Sample frame, m,
z up, substrate at z = 0; a sphere is ``((x, y, z), radius)``.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

__all__ = ["SLIDE_STEP", "clearance", "pocket", "separated", "settled", "slide",
           "support_height", "touching_along", "touching_one", "touching_two"]

SLIDE_STEP = 10e-9
"""m: the step of ``slide``."""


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
    ``others`` (``((cx, cy, cz), radius, margin)`` each), less each one's ``margin`` (m);
    +inf without others."""
    low, high = min(y0, y1), max(y0, y1)
    least = math.inf
    for (ox, oy, oz), radius, margin in others:
        dy = oy - min(max(oy, low), high)
        distance = math.sqrt((ox - x) ** 2 + dy * dy + (oz - z) ** 2)
        least = min(least, distance - radius - margin)
    return least


def _reach(centre, other: float, radius: float, gap: float = 0.0) -> float | None:
    """Horizontal distance (m) at which a sphere of ``radius`` on the substrate comes within
    ``gap`` of the sphere ``(centre, other)``; None if it passes above or below it."""
    reach, dz = other + radius + gap, centre[2] - radius
    if abs(dz) >= reach:
        return None
    return math.sqrt(reach * reach - dz * dz)


def touching_one(centre, other: float, radius: float, angle: float, gap: float = 0.0):
    """Centre ``(x, y, z)`` (m) of a sphere of ``radius`` on the substrate touching the sphere
    ``(centre, other)`` (surfaces ``gap`` apart) in the direction ``angle`` (rad from +x) in
    the x–y plane; None if it cannot touch it (the other floats above its reach)."""
    horizontal = _reach(centre, other, radius, gap)
    if horizontal is None:
        return None
    return (centre[0] + horizontal * math.cos(angle), centre[1] + horizontal * math.sin(angle),
            radius)


def touching_two(first, second, radius: float, near, gap: float = 0.0):
    """Centre ``(x, y, z)`` (m) of a sphere of ``radius`` on the substrate touching both
    spheres ``first`` and ``second`` (``(centre, radius)`` each; surfaces ``gap`` apart):
    of the two such points the one nearer ``near`` (x, y). None if none exists (they are
    too far apart, or too high)."""
    (c1, r1), (c2, r2) = first, second
    h1, h2 = _reach(c1, r1, radius, gap), _reach(c2, r2, radius, gap)
    if h1 is None or h2 is None:
        return None
    dx, dy = c2[0] - c1[0], c2[1] - c1[1]
    d = math.hypot(dx, dy)
    if d == 0.0 or d > h1 + h2 or d < abs(h1 - h2):
        return None
    along = (h1 * h1 - h2 * h2 + d * d) / (2.0 * d)
    across = math.sqrt(max(h1 * h1 - along * along, 0.0))
    mx, my = c1[0] + along * dx / d, c1[1] + along * dy / d
    points = [(mx - side * across * dy / d, my + side * across * dx / d) for side in (1.0, -1.0)]
    x, y = min(points, key=lambda p: math.hypot(p[0] - near[0], p[1] - near[1]))
    return x, y, radius


def touching_along(start, radius: float, spheres, gap: float = 0.0):
    """Centre ``(x, y, z)`` (m) of a sphere of ``radius`` on the substrate moved from
    ``start`` (x, y) along +x until it first touches one of ``spheres`` (``(centre,
    radius)`` each; surfaces ``gap`` apart). None if its line passes clear of them all.

    A sphere that starts already within ``gap`` of one it moves towards (its centre behind
    that one's along x) is at its target where it is: ``start`` itself. Skipping that one
    would push it on into it, to slide along it towards the next (bench pyramid seed 28:
    sphere 3, estimated 15 nm inside sphere 1's reach, was aimed at sphere 2 0.7 µm further
    and slid 0.36 µm sideways along sphere 1)."""
    x0, y = start[0], start[1]
    first = None
    for centre, other in spheres:
        horizontal = _reach(centre, other, radius, gap)
        if horizontal is None or abs(y - centre[1]) >= horizontal:
            continue
        x = centre[0] - math.sqrt(horizontal * horizontal - (y - centre[1]) ** 2)
        if x < x0 <= centre[0]:
            x = x0
        if x >= x0 and (first is None or x < first):
            first = x
    return None if first is None else (first, y, radius)


def pocket(spheres, radius: float):
    """Centre ``(x, y, z)`` (m) of a sphere of ``radius`` touching the three ``spheres``
    (``(centre, radius)`` each) from above: trilateration of distances ``r_i + radius``.
    None if the three leave no such point (too far apart, or collinear).

    The dot products and norms are NumPy's (``ndarray.dot``, as ``np.linalg.norm`` takes
    them: BLAS may fuse their multiply-adds); the rest is the same element-wise arithmetic
    in floats (``np.cross``'s products and differences, the candidates' sums in their
    order), so the same point to the bit without ``np.cross``'s and ``norm``'s wrappers (a
    stacking task's start, grasp and placement ticks: ≈ 0.1 ms of them)."""
    centres = np.array([c for c, _ in spheres], dtype=float)
    reach = [other + radius for _, other in spheres]
    p1, p2, p3 = centres
    gap = p2 - p1
    d = math.sqrt(gap.dot(gap))
    if d == 0.0:
        return None
    ex = gap / d
    i = float(ex @ (p3 - p1))
    ey = p3 - p1 - i * ex
    j = math.sqrt(ey.dot(ey))
    if j < 1e-12:
        return None
    ey /= j
    x = (reach[0] ** 2 - reach[1] ** 2 + d * d) / (2.0 * d)
    y = (reach[0] ** 2 - reach[2] ** 2 + i * i + j * j) / (2.0 * j) - i * x / j
    height_sq = reach[0] ** 2 - x * x - y * y
    if height_sq < 0.0:
        return None
    (e0, e1, e2), (f0, f1, f2) = ex.tolist(), ey.tolist()
    ez = (e1 * f2 - e2 * f1, e2 * f0 - e0 * f2, e0 * f1 - e1 * f0)
    base = [p + x * e + y * f for p, e, f in zip(p1.tolist(), (e0, e1, e2), (f0, f1, f2),
                                                  strict=True)]
    root = math.sqrt(height_sq)
    top = max(([b + (sign * root) * z for b, z in zip(base, ez, strict=True)]
               for sign in (1.0, -1.0)), key=lambda c: c[2])
    return top[0], top[1], top[2]


def settled(x: float, y: float, radius: float, others):
    """Where a sphere of ``radius`` let go at ``(x, y)`` over ``others`` (``(centre,
    radius)`` each) comes to rest, ``(x, y, z)`` (m): over the triangle of the centres of
    three of them it rolls into their pocket (the nearest, if several); elsewhere it stays
    on the highest one under it, or on the substrate."""
    best, nearest = None, math.inf
    for three in combinations(others, 3):
        if not _inside((x, y), *(centre[:2] for centre, _ in three)):
            continue
        point = pocket(three, radius)
        if point is not None and math.hypot(point[0] - x, point[1] - y) < nearest:
            best, nearest = point, math.hypot(point[0] - x, point[1] - y)
    if best is not None:
        return best
    return x, y, max(support_height(x, y, radius, others) or radius, radius)


def _inside(p, a, b, c) -> bool:
    """Whether the point ``p`` lies in the triangle ``a, b, c`` (x–y)."""

    def side(u, v) -> float:
        return (v[0] - u[0]) * (p[1] - u[1]) - (v[1] - u[1]) * (p[0] - u[0])

    signs = (side(a, b), side(b, c), side(c, a))
    return all(s >= 0.0 for s in signs) or all(s <= 0.0 for s in signs)


def separated(x: float, y: float, z: float, radius: float, others, sweeps: int = 8):
    """``(x, y)`` (m) moved out of every sphere of ``others`` it would enter, in the x–y
    plane along the line of centres (a sphere on the substrate slides along the spheres it
    meets); ``sweeps`` passes over ``others`` settle a point pressed against two."""
    for _ in range(sweeps):
        moved = False
        for (ox, oy, oz), other in others:
            reach_sq = (radius + other) ** 2 - (oz - z) ** 2
            if reach_sq <= 0.0:
                continue
            dx, dy = x - ox, y - oy
            distance = math.hypot(dx, dy)
            reach = math.sqrt(reach_sq)
            if 0.0 < distance < reach:
                x, y = ox + dx * reach / distance, oy + dy * reach / distance
                moved = True
        if not moved:
            break
    return x, y


def slide(x: float, y: float, z: float, radius: float, to_x: float, others):
    """Where a sphere on the substrate pushed along +x from ``(x, y)`` until its centre
    reaches ``to_x`` ends (x, y; m): it advances in steps of ``SLIDE_STEP``, each followed
    by ``separated``, so that it slides along the spheres it meets (into the notch of two,
    or off the side of one), and stops where a step no longer moves it (blocked)."""
    for _ in range(_MAX_SLIDE_STEPS):
        if x >= to_x:
            break
        nx, ny = separated(min(x + SLIDE_STEP, to_x), y, z, radius, others)
        moved = math.hypot(nx - x, ny - y)
        x, y = nx, ny
        if moved < 0.01 * SLIDE_STEP:
            break
    return x, y


_MAX_SLIDE_STEPS = 100_000
"""Bound of ``slide``'s steps (1 mm): a push is a few µm."""
