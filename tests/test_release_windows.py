"""The parting path's checks only near the neighbours (``release._free_run``): the same
answer, to the bit, as checking every step of the path."""

import math
import random

from dualtip.plugins.automations import release
from dualtip.plugins.automations.release import PART_STEP, _free_run, _near
from dualtip.supervisor.estimation.layout import clearance


def _every_step(clear, distance: float) -> float:
    """Every step checked (``_free_run`` before the windows)."""
    steps = min(max(1, math.ceil(distance / PART_STEP)), release.MAX_STEPS)
    for step in range(1, steps + 1):
        along = distance * step / steps
        if clear(along) < 0.0:
            return along - PART_STEP
    return distance


def _scene(rng: random.Random):
    start = (rng.uniform(-3e-6, 3e-6), rng.uniform(-3e-6, 3e-6), rng.uniform(0.5e-6, 3e-6))
    others = [((start[0] + rng.uniform(-6e-6, 6e-6), start[1] + rng.uniform(-8e-6, 8e-6),
                rng.uniform(2.3e-6, 2.7e-6)), rng.uniform(2.3e-6, 2.7e-6),
               rng.choice((50e-9, 50e-9 + rng.uniform(0.0, 1e-6))))
              for _ in range(rng.randrange(0, 5))]
    return start, others


def test_windows_give_every_steps_answer_along_y_and_x():
    rng = random.Random(17)
    blocked = 0
    for _ in range(1500):
        (x, y, z), others = _scene(rng)
        distance = rng.choice((3e-6, rng.uniform(0.05e-6, 8e-6)))
        for side in (1.0, -1.0):
            paths = ((lambda a, x=x, y=y, z=z, o=others, s=side:
                      clearance(x, y + s * a, y + s * a, z, o), 1),
                     (lambda a, x=x, y=y, z=z, o=others, s=side:
                      clearance(x + s * a, y, y, z, o), 0))
            for clear, axis in paths:
                expected = _every_step(clear, distance)
                got = _free_run(clear, distance, _near((x, y, z), axis, side, others))
                assert got == expected or (math.isnan(got) and math.isnan(expected))
                blocked += expected < distance
    assert blocked > 1000  # the neighbours did stop many paths short


def test_a_path_grazing_a_neighbour_stops_where_every_step_does():
    """A neighbour whose margin the path touches within rounding: the boundary steps are
    checked, not skipped."""
    others = [((0.0, 2e-6, 1e-6), 1e-6, 0.0)]
    for z in (1e-6 + 1e-6 * (1 - 1e-15), 1e-6 + 1e-6, 2e-6 - 1e-13):
        def clear(along, z=z):
            return clearance(0.0, along, along, z, others)
        assert _free_run(clear, 4e-6, _near((0.0, 0.0, z), 1, 1.0, others)) == \
            _every_step(clear, 4e-6)


def test_non_finite_margin_checks_every_step():
    others = [((0.0, 2e-6, 1e-6), 1e-6, math.nan)]
    assert _near((0.0, 0.0, 1e-6), 1, 1.0, others) == [(-math.inf, math.inf)]
    assert _free_run(lambda a: clearance(0.0, a, a, 1e-6, others), 3e-6,
                     _near((0.0, 0.0, 1e-6), 1, 1.0, others)) == 3e-6


def test_a_path_of_no_length_beside_a_neighbour_is_checked_as_every_step_would():
    """``distance`` 0: the steps are not apart, so there is no window to place them in."""
    others = [((0.0, 1e-6, 1e-6), 1e-6, 50e-9)]
    def clear(along):
        return clearance(0.0, along, along, 1e-6, others)
    near = _near((0.0, 0.0, 1e-6), 1, 1.0, others)
    assert near, "the neighbour is within reach"
    assert _free_run(clear, 0.0, near) == _every_step(clear, 0.0) == -PART_STEP


def test_a_long_path_capped_at_max_steps_stops_where_every_step_does():
    others = [((0.0, 30e-6, 1e-6), 1e-6, 50e-9)]
    distance = release.MAX_STEPS * PART_STEP * 4  # steps farther apart than PART_STEP
    def clear(along):
        return clearance(0.0, along, along, 1e-6, others)
    got = _free_run(clear, distance, _near((0.0, 0.0, 1e-6), 1, 1.0, others))
    assert got == _every_step(clear, distance) < distance
