"""Sphere–sphere contacts: spheres do not interpenetrate, and touching spheres adhere.

Sample frame, m, z up, substrate at z = 0. Quasi-static mechanics on ``Sphere`` objects; the
world and the grip call it when a sphere is placed, dropped, pushed or carried.

SPEC §4: a pair that touches adheres by DMT, pull-off ``2πR*W`` (``pair_pull_off``) with the
reduced radius ``R* = R1·R2/(R1 + R2)`` and the pair's work of adhesion ``W = √(W1·W2)``
(the geometric mean: with ``W_ii = 2γ_i`` for a sphere on its like, Berthelot's combining
rule ``W_12 = 2√(γ1·γ2)`` for the interface of two). At this scale a sphere's weight (≈ 1 pN)
is a millionth of that adhesion (≈ 0.5 µN), so

- a freed sphere stays where it first touches (``settle``): it drops straight down until it
  meets the substrate or a sphere, and does not roll down over it (rolling resistance, 1 %
  of the pull-off, is ≈ 10⁴ times its weight);
- a sphere pushed along the substrate into a neighbour (``push``) cannot go through it and
  goes round it only by sliding at the pair's contact, against Coulomb friction
  (``adhesion.friction``) on the adhesive load plus the compression, with the rolling
  resistance on the glass on top: it jams, or slides with the tip pressing on it harder;
- a neighbour that stops a push stays put (the pair rolling together would slide at their
  contact, against the same friction; its substrate contact holds it too);
- a sphere lifted off spheres (the grip) pulls off when the pull exceeds the sum of the
  pairs' pull-offs (``pull_off``).

``seat`` is the frictionless descent into a pocket, for the scene as prepared (a stacked
sphere of the map was set down in its pocket, ``dualtip.plugins.sim.setup``).
"""

from __future__ import annotations

import math

__all__ = ["PULL_OFF", "SETTLE_STEP", "adhesive_load", "pair_pull_off", "part", "pull_off", "push",
           "resting_height", "seat", "separate", "settle", "touching"]

PULL_OFF = {"dmt": 2.0, "jkr": 1.5}
"""Pull-off force of a contact in units of πR*W, by contact model (``adhesion.model``): DMT
(stiff, small spheres: a long-range attraction outside the contact) gives 2πR*W, JKR
(compliant, large: a neck that tears at the contact's edge) 1.5πR*W. On a flat R* = R."""

SETTLE_STEP = 5e-9
"""m: the descent per iteration of ``seat`` (the tolerance of the resting height)."""
_ITERATIONS = 20000
_TOUCH = 1e-9
"""m: a sphere this close to another counts as touching it (its contact constrains the
way down, it adheres)."""
_PART_MARGIN = 1e-13
"""m: ``part`` leaves each parted pair this much further apart than touching (so rounding
cannot leave them interpenetrating)."""


def pair_pull_off(a, b) -> float:
    """Pull-off force (N) of the contact of spheres ``a`` and ``b``: ``PULL_OFF·π·R*·W`` with
    ``R* = R_a·R_b/(R_a + R_b)`` and ``W = √(W_a·W_b)`` (the module's docstring); ``a``'s
    contact model."""
    reduced = a.radius * b.radius / (a.radius + b.radius)
    return PULL_OFF[a.model] * math.pi * reduced * math.sqrt(a.work * b.work)


def touching(sphere, others) -> list:
    """The spheres of ``others`` within ``_TOUCH`` of ``sphere``'s surface."""
    c, near = sphere.centre, []
    for other in others:
        if math.dist(c, other.centre) <= sphere.radius + other.radius + _TOUCH:
            near.append(other)
    return near


def adhesive_load(sphere, others) -> float:
    """Sum (N) of the pull-offs of ``sphere``'s contacts with the spheres of ``others`` it
    touches (``pair_pull_off``): the adhesive load friction acts on."""
    return sum(pair_pull_off(sphere, other) for other in touching(sphere, others))


def pull_off(sphere, centre, others) -> float:
    """Pull-off force (N) of ``sphere`` at ``centre`` (m) from its support when lifted straight
    up: its own ``pull_off_force`` on the substrate (``centre`` within ``_TOUCH`` of its
    radius), else the sum over the spheres of ``others`` it touches there of each pair's
    pull-off projected on the vertical (the contact normal's z; only contacts below the
    centre hold it down)."""
    if centre[2] <= sphere.radius + _TOUCH:
        return sphere.pull_off_force()
    total = 0.0
    for other in others:
        distance = math.dist(centre, other.centre)
        normal_z = (centre[2] - other.centre[2]) / distance
        if distance <= sphere.radius + other.radius + _TOUCH and normal_z > 0.0:
            total += pair_pull_off(sphere, other) * normal_z
    return total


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


def push(sphere, offset, move: float, others, *, stiffness: float, friction: float,
         resistance: float) -> float:
    """Move ``sphere``, on the substrate, by ``move`` (m) along the horizontal ``offset``
    (m, from the pushing tip to its centre: the push's direction) against the neighbours of
    ``others`` it meets; returns the part of ``move`` (m) it did not make (the tip's press is
    that much deeper).

    Free, it moves the whole way. Meeting a neighbour (the first one along the way) it stops
    at touch, and the push left, ``e``, presses on it with ``F = stiffness·e`` (N;
    ``stiffness`` in N/m of push left) along ``direction``, at the angle ``φ`` from the
    contact's inward normal: ``F·cos φ`` compresses the contact, ``F·sin φ`` is along it. It
    slides round the neighbour only if ``F·sin φ > μ·(P + F·cos φ) + resistance`` (``μ`` =
    ``friction``, ``P`` the pair's pull-off ``pair_pull_off``, ``resistance`` its rolling
    resistance on the substrate, N), and then only until the push left is back at that
    balance, ``e* = (μ·P + resistance)/(stiffness·(sin φ − μ·cos φ))``: sliding ``u`` along
    the contact advances it ``u·sin φ`` along the push. Within the friction cone
    (``tan φ ≤ μ``) it jams whatever the force. A slide into a second neighbour (the notch of
    two) jams at the touch.
    """
    c = sphere.centre
    rho = math.hypot(offset[0], offset[1])
    dx, dy = offset[0] / rho, offset[1] / rho
    hit, step = None, move
    for other in others:
        reach_h = _reach_h(sphere, other)
        if reach_h is None:
            continue
        o = other.centre
        wx, wy = c[0] - o[0], c[1] - o[1]
        along = wx * dx + wy * dy
        if along >= 0.0:
            continue
        disc = along * along - (wx * wx + wy * wy) + reach_h * reach_h
        if disc < 0.0:
            continue
        s = max(-along - math.sqrt(disc), 0.0)
        if s < step:
            hit, step = other, s
    c[0] += step * offset[0] / rho
    c[1] += step * offset[1] / rho
    if hit is None:
        return 0.0
    left = move - step
    touch = (c[0], c[1])
    o, reach_h = hit.centre, _reach_h(sphere, hit)
    nx, ny = (c[0] - o[0]) / reach_h, (c[1] - o[1]) / reach_h
    cos_phi = -(dx * nx + dy * ny)
    tx, ty = dx + cos_phi * nx, dy + cos_phi * ny
    sin_phi = math.hypot(tx, ty)
    force = stiffness * left
    pull = pair_pull_off(sphere, hit)
    if sin_phi < 1e-9 or force * sin_phi <= friction * (pull + force * cos_phi) + resistance:
        return left
    balance = (friction * pull + resistance) / (stiffness * (sin_phi - friction * cos_phi))
    slide = (left - balance) / sin_phi
    c[0] += slide * tx / sin_phi
    c[1] += slide * ty / sin_phi
    rx, ry = c[0] - o[0], c[1] - o[1]
    r = math.hypot(rx, ry)
    c[0], c[1] = o[0] + rx * reach_h / r, o[1] + ry * reach_h / r
    for other in others:
        reach_o = None if other is hit else _reach_h(sphere, other)
        if reach_o is not None and math.hypot(c[0] - other.centre[0],
                                              c[1] - other.centre[1]) < reach_o:
            c[0], c[1] = touch
            return left
    return left - slide * sin_phi


def _reach_h(sphere, other) -> float | None:
    """Horizontal centre distance (m) at which ``sphere`` touches ``other`` at their heights,
    or None when they cannot touch side by side."""
    reach = sphere.radius + other.radius
    dz = sphere.centre[2] - other.centre[2]
    if abs(dz) >= reach:
        return None
    return math.sqrt(reach * reach - dz * dz)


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
    """Let a freed sphere come to rest where it first touches (the module's docstring): moved
    out of any sphere of ``others`` it entered (along the line of centres), it stays if it
    touches one of them or the substrate; otherwise it drops straight down onto the first
    surface under it (``resting_height``) and adheres there."""
    c, radius = sphere.centre, sphere.radius
    for _ in range(8):
        if not separate(sphere, others):
            break
    if c[2] <= radius:
        c[2] = radius
        separate(sphere, others, horizontal=True)
        return
    if touching(sphere, others):
        return
    c[2] = resting_height(radius, c[0], c[1], others)


def seat(sphere, others) -> None:
    """Seat a sphere of the prepared scene: it slides down over the spheres it touches,
    frictionless, until it sits on the substrate or in a place it cannot leave downwards (a
    pocket of ``others``).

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
