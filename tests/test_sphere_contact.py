"""Sphere–sphere contact in the simulator (issue 14): touching spheres adhere (DMT, 2πR*W),
a sphere pushed into a neighbour goes round it only by sliding against friction on that
adhesion, a sphere on others stays put against a push below it, a pair pulled harder than
its pull-off separates.

Driven directly on the world: Tip I ``h0`` above the glass pushes s3 along +x at 0.5 µm/s
(the nanostage moving the sample along −x) into s2, met after 200 nm at the angle ``φ``
between the push and the contact's inward normal. Before the fix s3 glided round s2 at no
cost (``contacts.separate``, horizontal): the tip's amplitude stayed at its rolling level.
"""

from __future__ import annotations

import math

import pytest
from dualtip.plugins.sim import contacts
from dualtip.plugins.sim.world import Sphere, World
from pickplace_fixtures import GAP, H0, configs, lift, section, squeeze

R = 2.5e-6
APPROACH = 200e-9
"""m: s3 rolls this far before it meets s2."""
W = 0.07


def pushing(angle_deg: float, friction: float | None = None) -> tuple[World, Sphere]:
    """s3 at the origin with Tip I 30 nm behind it along −x, s2 met at ``angle_deg``."""
    rig, sim = configs({"adhesion": {"friction": friction}} if friction is not None else None)
    a = math.radians(angle_deg)
    s3 = Sphere("s3", [0.0, 0.0, R], R, W)
    s2 = Sphere("s2", [APPROACH + 2 * R * math.cos(a), 2 * R * math.sin(a), R], R, W)
    world = World(rig, sim, [s3, s2], seed=0)
    world.motorized.position[:] = [-section(R, H0) - 30e-9, 0.0, H0]
    world.motorized.setpoint[:] = world.motorized.position
    return world, s3


def push(world: World, travel: float) -> list[tuple[float, float, float]]:
    """Advance Tip I by ``travel`` (m); per 1 ms tick: (advance m, amplitude m, s3's y m)."""
    s3, log, x = world.sphere("s3"), [], 0.0
    while x < travel:
        x += 0.5e-9
        world.nanostage.command(-x, 0.0, 0.0)
        world.step(1e-3)
        log.append((x, world.amplitude["I"], s3.centre[1]))
    return log


def rolling_level(log) -> float:
    """Tip I's amplitude while s3 rolls free (100–150 nm of advance)."""
    levels = [a for x, a, _ in log if 100e-9 <= x <= 150e-9]
    assert max(levels) - min(levels) < 1e-9, "rolls at a steady press"
    return sum(levels) / len(levels)


def test_a_near_head_on_push_jams_and_the_tip_presses_on():
    world, s3 = pushing(10.0)
    log = push(world, 0.6e-6)
    level = rolling_level(log)
    assert abs(s3.centre[1]) < 1e-9, "no sideways travel: within the friction cone it jams"
    assert s3.centre[0] == pytest.approx(APPROACH, abs=2e-9), "stopped at touch"
    assert math.dist(s3.centre, world.sphere("s2").centre) >= 2 * R - 1e-12
    assert log[-1][1] < level - 30e-9, "the tip presses into the jammed sphere: felt"


def test_an_oblique_push_slides_only_against_friction():
    """At 20° (beyond the friction cone, tan φ > μ = 0.2) s3 slides round s2 with the tip
    pressing deeper by the balance of friction (7 nm of amplitude at the touch, less as the
    contact turns towards the side); frictionless it glides with the press unchanged."""
    world, s3 = pushing(20.0)
    log = push(world, 0.6e-6)
    free_world, free = pushing(20.0, friction=0.0)
    free_log = push(free_world, 0.6e-6)
    drop = rolling_level(log) - min(a for x, a, _ in log if x > APPROACH)
    free_drop = rolling_level(free_log) - min(a for x, a, _ in free_log if x > APPROACH)
    assert abs(free.centre[1]) > 400e-9, "frictionless, it glides round s2"
    assert free_drop < 0.5e-9, "and the tip feels nothing"
    assert abs(free.centre[1]) - abs(s3.centre[1]) > 5e-9, "it slides, less far"
    assert 6e-9 < drop < 8e-9, "the tip presses deeper: beyond rig.yaml's touch_drop (3 nm)"


def test_the_slide_leaves_the_push_at_friction_on_the_adhesion():
    """``contacts.push``: the press left is the balance e* = (μP + r)/(k(sin φ − μ cos φ))."""
    phi, k, mu, r = math.radians(40.0), 25.0, 0.2, 10e-9
    s3 = Sphere("s3", [0.0, 0.0, R], R, W)
    s2 = Sphere("s2", [2 * R * math.cos(phi), 2 * R * math.sin(phi), R], R, W)
    left = contacts.push(s3, (1e-6, 0.0), 50e-9, [s2], stiffness=k, friction=mu, resistance=r)
    pull = 2 * math.pi * (R / 2) * W
    assert contacts.pair_pull_off(s3, s2) == pytest.approx(pull, rel=1e-12)
    balance = (mu * pull + r) / (k * (math.sin(phi) - mu * math.cos(phi)))
    assert left == pytest.approx(balance, rel=0.02)
    assert s3.centre[1] < -10e-9, "slid round s2, away from it"
    assert math.dist(s3.centre, s2.centre) == pytest.approx(2 * R, rel=1e-9)


def test_a_pair_adheres_by_the_reduced_radius_and_the_geometric_mean_work():
    a, b = Sphere("a", [0, 0, 2e-6], 2e-6, 0.04), Sphere("b", [5e-6, 0, 3e-6], 3e-6, 0.09)
    assert contacts.pair_pull_off(a, b) == pytest.approx(
        2 * math.pi * (2e-6 * 3e-6 / 5e-6) * math.sqrt(0.04 * 0.09), rel=1e-12)


def _layer() -> list[Sphere]:
    side = 2 * R + 20e-9
    ell = side / math.sqrt(3.0)
    return [Sphere(f"s{i}", [ell * math.cos(a), ell * math.sin(a), R], R, W)
            for i, a in enumerate((math.pi / 2, -math.pi / 6, 7 * math.pi / 6), start=1)]


@pytest.mark.parametrize("supports", [2, 3])
def test_a_sphere_on_others_stays_put_against_a_push_below_its_adhesion(supports):
    rig, sim = configs()
    layer = _layer()[:supports]
    top = Sphere("s4", [0.0, 0.0, 12e-6], R, W)
    contacts.settle(top, layer)
    rest = list(top.centre)
    assert len(contacts.touching(top, layer)) >= 1
    world = World(rig, sim, [*layer, top], seed=0)
    hold = sim.adhesion.friction * contacts.adhesive_load(top, layer)
    depth, k = sim.tapping.press_depth, sim.grip.lateral_stiffness
    for share, nudge in ((0.9, sim.tapping.tap_nudge), (1.5, 0.0)):
        press = depth + share * hold / k
        world.motorized.position[:] = [rest[0] - (R - press), rest[1], rest[2]]
        world._push(top, "I", press, nudge)
        if share < 1.0:
            assert top.centre == rest, "held where it touched"
    assert top.centre[0] > rest[0] + 0.4 * hold / k, "pushed harder, it moves"


def test_a_sphere_released_on_a_pocket_edge_stays_where_it_touched():
    """bench pyramid seeds 25, 33: s4 let go beyond the edge of its supports' triangle fell
    to the glass; it adheres where it touched."""
    layer = _layer()
    top = Sphere("s4", [0.0, -1.6e-6, 0.0], R, W)
    top.centre[2] = contacts.resting_height(R, 0.0, -1.6e-6, layer)
    before = list(top.centre)
    contacts.settle(top, layer)
    assert top.centre == before
    assert top.centre[2] > 2 * R


def test_a_sphere_lifted_off_another_pulls_off_at_the_pairs_adhesion():
    """The grip lifts s1 off s0 (not the glass): it pulls off at 2πR*W, half the glass's."""
    rig, sim = configs()
    base = Sphere("s0", [0.0, 0.0, R], R, W)
    top = Sphere("s1", [0.0, 0.0, 3 * R], R, W)
    world = World(rig, sim, [base, top], seed=0)
    height = 2 * R + H0
    reach = section(R, H0) + GAP
    world.motorized.position[:] = [-reach, 0.0, height]
    world.motorized.setpoint[:] = world.motorized.position
    world.manual.position = [reach, 0.0, height]
    squeeze(world, 0.35e-6)
    assert world.grip.sphere is top
    f0 = world.force["I"] + world.force["II"]
    record: list = []
    lift(world, 1.0e-6, record=record)
    pull = f0 - min(f for _, _, f in record)
    assert world.grip.pulled_off
    assert pull == pytest.approx(contacts.pair_pull_off(top, base), rel=0.02)
    assert pull < 0.6 * top.pull_off_force()
    assert top.centre[2] > 3 * R + 0.3e-6, "separated, carried up"
    assert base.centre == [0.0, 0.0, R], "the lower sphere stays on the glass"
