"""The simulated truth is not what the supervisor is told (SPEC §4, §7): the true spheres
differ from the protocol's map by ``map_error`` and are physical (no interpenetration), the
true constants differ from rig.yaml's by ``calibration_spread``. Read through the sim
adapter (``make_setup``) and its evaluator, as a run's summary does."""

from __future__ import annotations

import math
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.sim.contacts import resting_height
from dualtip.plugins.sim.setup import make_setup
from dualtip.plugins.sim.world import Sphere
from dualtip.supervisor.inputs.protocol import Scene, SphereSpec
from dualtip.supervisor.registry import SetupRequest
from pickplace_fixtures import ON_MAP

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / "config" / "sim.yaml"
MAP_ERROR = {"map_error": {"position": "0.3 um", "radius": "0.2 um"}}
SPREAD = 0.03
R = 2.5e-6


def build(rig_config, scene: Scene, seed: int, overrides: dict | None = None):
    """``(setup, evaluator)`` of the sim adapter for ``scene``."""
    request = SetupRequest(sim_path=SIM, scene=scene, seed=seed,
                           options={"sim_overrides": overrides or {}})
    return make_setup(rig_config, request)


def grid(n: int = 5, pitch: float = 10e-6) -> Scene:
    """``n × n`` spheres of radius R on the substrate, ``pitch`` apart (none touching)."""
    return Scene(spheres=[SphereSpec(id=f"s{i}_{j}", position=(i * pitch, j * pitch), radius=R)
                          for i in range(n) for j in range(n)])


def layer_and_top() -> Scene:
    """Seven spheres touching in the map (a hexagon around one) and one resting on three of
    them (its map z in their pocket)."""
    spheres = [SphereSpec(id="c", position=(0.0, 0.0), radius=R)]
    for k in range(6):
        angle = k * math.pi / 3
        spheres.append(SphereSpec(id=f"h{k}", position=(2 * R * math.cos(angle),
                                                        2 * R * math.sin(angle)), radius=R))
    x, y = 2 * R / 3 * (1 + 0.5), 2 * R / 3 * math.sqrt(3) / 2  # centroid of c, h0, h1
    under = [Sphere(s.id, [*s.position, R], R, 0.07) for s in spheres[:3]]
    spheres.append(SphereSpec(id="top", position=(x, y, resting_height(R, x, y, under)),
                              radius=R))
    return Scene(spheres=spheres)


def truth(evaluator, scene: Scene) -> dict[str, tuple[tuple[float, float, float], float]]:
    return {s.id: evaluator.sphere(s.id) for s in scene.spheres}


def test_without_map_error_the_truth_is_the_map(rig_config):
    scene = layer_and_top()
    _, evaluator = build(rig_config, scene, 3, ON_MAP)
    for spec in scene.spheres:
        centre, radius = evaluator.sphere(spec.id)
        assert centre == (*spec.position[:2], spec.position[2] if len(spec.position) == 3
                          else spec.radius)
        assert radius == spec.radius


def test_the_map_error_leaves_every_other_stream_as_it_was(rig_config):
    """Same seed with and without map error: the same adhesion per sphere, the same true
    constants, the same noise, the same operator."""
    scene = grid(3)
    plain_setup, plain = build(rig_config, scene, seed=5)
    setup, errant = build(rig_config, scene, seed=5, overrides=MAP_ERROR)
    assert [s.work for s in errant.world.spheres] == [s.work for s in plain.world.spheres]
    assert errant.world.constants == plain.world.constants
    assert errant.world.rng.random() == plain.world.rng.random()
    assert setup.console.rng.random() == plain_setup.console.rng.random()


def test_true_centres_and_radii_scatter_about_the_map_as_configured(rig_config):
    scene = grid(5)
    dx, dr = [], []
    for seed in range(12):
        _, evaluator = build(rig_config, scene, seed=seed, overrides=MAP_ERROR)
        for spec in scene.spheres:
            (x, y, z), radius = evaluator.sphere(spec.id)
            dx += [x - spec.position[0], y - spec.position[1]]
            dr.append(radius - spec.radius)
            assert z == radius  # on the substrate: z is the true radius
    dx, dr = np.array(dx), np.array(dr)
    assert len(dx) == 600
    assert np.std(dx) == pytest.approx(0.3e-6, rel=0.1)  # σ per axis
    assert abs(np.mean(dx)) < 0.05e-6
    assert np.all(np.abs(dr) <= 0.2e-6)  # uniform within ±0.2 µm
    assert np.std(dr) == pytest.approx(0.2e-6 / math.sqrt(3), rel=0.15)
    assert np.abs(dr).max() > 0.15e-6


@pytest.mark.parametrize("seed", range(6), ids=lambda s: f"seed{s}")
def test_no_two_true_spheres_interpenetrate_at_start(rig_config, seed):
    scene = layer_and_top()
    _, evaluator = build(rig_config, scene, seed=seed, overrides=MAP_ERROR)
    spheres = truth(evaluator, scene)
    for (a, (ca, ra)), (b, (cb, rb)) in combinations(spheres.items(), 2):
        assert math.dist(ca, cb) >= ra + rb - 1e-12, f"{a} and {b} interpenetrate"
    for name, ((_, _, z), radius) in spheres.items():
        if name != "top":
            assert z == pytest.approx(radius, abs=1e-15), f"{name} left the substrate"


@pytest.mark.parametrize("seed", range(6), ids=lambda s: f"seed{s}")
def test_a_sphere_mapped_on_others_settles_onto_them(rig_config, seed):
    """Its true place under the map's: it rests on the substrate or in a pocket (touching at
    least one sphere below it within the settling step), never floating."""
    scene = layer_and_top()
    _, evaluator = build(rig_config, scene, seed=seed, overrides=MAP_ERROR)
    spheres = truth(evaluator, scene)
    (x, y, z), radius = spheres.pop("top")
    others = [Sphere(n, list(c), r, 0.07) for n, (c, r) in spheres.items()]
    assert z == pytest.approx(resting_height(radius, x, y, others), abs=10e-9)
    assert z > 2 * R, "it still rests on the first layer"


def test_two_spheres_placed_on_one_spot_are_parted(rig_config):
    scene = Scene(spheres=[SphereSpec(id="a", position=(0.0, 0.0), radius=R),
                           SphereSpec(id="b", position=(1e-6, 0.0), radius=R)])
    _, evaluator = build(rig_config, scene, seed=0, overrides=MAP_ERROR)
    (ca, ra), (cb, rb) = evaluator.sphere("a"), evaluator.sphere("b")
    assert math.dist(ca, cb) == pytest.approx(ra + rb, abs=1e-12)


# -- calibration ------------------------------------------------------------------------


def constants(rig_config, seed: int, spread: float, **extra):
    """``(setup, world)`` of a one-sphere scene with ``calibration_spread = spread``."""
    overrides = {"calibration_spread": spread, **extra}
    setup, evaluator = build(rig_config, grid(1), seed=seed, overrides=overrides)
    return setup, evaluator.world


def test_without_spread_the_constants_are_rig_yamls(rig_config, sim_config):
    true = constants(rig_config, 1, 0.0)[1].constants
    for tip in ("I", "II"):
        calibrated = getattr(rig_config.cantilevers, tip)
        assert true.beta[tip] == calibrated.beta
        assert true.sensitivity[tip] == calibrated.k_n * calibrated.S_n
    assert true.tube_hysteresis == sim_config.piezotube.hysteresis
    assert true.tube_gain == 1.0


def test_the_true_constants_spread_about_the_calibration_as_configured(rig_config, sim_config):
    ratios: dict[str, list[float]] = {"beta": [], "sensitivity": [], "hysteresis": [],
                                      "gain": []}
    for seed in range(150):
        true = constants(rig_config, seed, SPREAD)[1].constants
        for tip in ("I", "II"):
            calibrated = getattr(rig_config.cantilevers, tip)
            ratios["beta"].append(true.beta[tip] / calibrated.beta)
            ratios["sensitivity"].append(true.sensitivity[tip] / (calibrated.k_n * calibrated.S_n))
        ratios["hysteresis"].append(true.tube_hysteresis / rig_config.piezotube_model.hysteresis)
        ratios["gain"].append(true.tube_gain)
    for name, values in ratios.items():
        values = np.array(values) - 1.0
        assert np.std(values) == pytest.approx(SPREAD, rel=0.2), name
        assert abs(np.mean(values)) < 0.01, name


@pytest.mark.parametrize("seed", [0, 1, 2], ids=lambda s: f"seed{s}")
def test_the_photodiodes_read_through_the_true_constants(rig_config, seed):
    """What the supervisor computes with rig.yaml's β and k_n·S_n is off the truth by the
    ratio of calibrated to true constants (noise off)."""
    quiet = {"tapping": {"noise": 0}, "force_noise": 0}
    setup, world = constants(rig_config, seed, SPREAD, **quiet)
    true = world.constants
    world.force["I"], world.force["II"] = 1e-6, -2e-6
    reading = setup.rig.read()
    for tip, force in (("I", 1e-6), ("II", -2e-6)):
        calibrated = getattr(rig_config.cantilevers, tip)
        amplitude = calibrated.beta * getattr(reading, f"amplitude_{tip}")
        assert amplitude / world.amplitude[tip] == pytest.approx(calibrated.beta / true.beta[tip])
        gain = calibrated.k_n * calibrated.S_n
        measured = gain * getattr(reading, f"deflection_{tip}")
        assert measured / force == pytest.approx(gain / true.sensitivity[tip])
        assert measured != pytest.approx(force, rel=1e-6)


@pytest.mark.parametrize("seed", [0, 1], ids=lambda s: f"seed{s}")
def test_the_piezotube_moves_by_its_true_gain_and_hysteresis(rig_config, sim_config, seed):
    setup, world = constants(rig_config, seed, SPREAD, piezotube={"drift": 0})
    true, tube = world.constants, world.piezotube
    positions = []
    for x in (2e-6, 3e-6):  # past the play: the lag is full and constant
        setup.rig.move("piezotube", x, 0.0, 0.0)
        tube.step(1e-3)
        positions.append(tube.position[0])
    half = sim_config.piezotube.hysteresis_span / 2
    assert (positions[1] - positions[0]) / 1e-6 == pytest.approx(true.tube_gain)
    lag = 3e-6 * true.tube_gain - positions[1]
    assert lag == pytest.approx(true.tube_gain * true.tube_hysteresis * half)
    assert true.tube_gain != 1.0 and true.tube_hysteresis != sim_config.piezotube.hysteresis
