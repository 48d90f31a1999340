"""``layout.pocket`` in floats gives the point NumPy's vector form gave, to the bit (a
stacking task's target and its placed sphere's rest depend on it)."""

import math

import numpy as np
from dualtip.supervisor.estimation.layout import pocket


def _vector_pocket(spheres, radius: float):
    """The trilateration as written with NumPy's vector operations (the reference)."""
    centres = np.array([c for c, _ in spheres], dtype=float)
    reach = [other + radius for _, other in spheres]
    p1, p2, p3 = centres
    d = float(np.linalg.norm(p2 - p1))
    if d == 0.0:
        return None
    ex = (p2 - p1) / d
    i = float(ex @ (p3 - p1))
    ey = p3 - p1 - i * ex
    j = float(np.linalg.norm(ey))
    if j < 1e-12:
        return None
    ey /= j
    x = (reach[0] ** 2 - reach[1] ** 2 + d * d) / (2.0 * d)
    y = (reach[0] ** 2 - reach[2] ** 2 + i * i + j * j) / (2.0 * j) - i * x / j
    height_sq = reach[0] ** 2 - x * x - y * y
    if height_sq < 0.0:
        return None
    ez = np.cross(ex, ey)
    top = max((p1 + x * ex + y * ey + sign * math.sqrt(height_sq) * ez for sign in (1.0, -1.0)),
              key=lambda c: c[2])
    return float(top[0]), float(top[1]), float(top[2])


def test_random_triangles_give_the_vector_forms_point_bit_for_bit():
    rng = np.random.default_rng(17)
    found = 0
    for _ in range(3000):
        radius = float(rng.uniform(2.3e-6, 2.7e-6))
        spheres = []
        for angle in (90.0, -30.0, 210.0):
            r = float(rng.uniform(2.3e-6, 2.7e-6))
            spread = float(rng.choice((0.3e-6, 3e-6)))
            a = math.radians(angle)
            spheres.append(((2.9e-6 * math.cos(a) + float(rng.normal(0, spread)),
                             2.9e-6 * math.sin(a) + float(rng.normal(0, spread)),
                             r + float(rng.normal(0, 0.1e-6))), r))
        expected = _vector_pocket(spheres, radius)
        assert pocket(spheres, radius) == expected
        found += expected is not None
    assert found > 1000


def test_degenerate_triangles_have_no_pocket():
    same = ((0.0, 0.0, 2.5e-6), 2.5e-6)
    assert pocket([same, same, ((5e-6, 0.0, 2.5e-6), 2.5e-6)], 2.5e-6) is None
    line = [((k * 5e-6, 0.0, 2.5e-6), 2.5e-6) for k in range(3)]
    assert pocket(line, 2.5e-6) is None
