"""The scene estimate (SPEC §7): seeded from the map, aged by the drift, updated only by what
the supervisor measures (alignment, grasp, placement, push), carried with the nanostage."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from dualtip.supervisor.estimation import measurements
from dualtip.supervisor.estimation.measurements import Contact
from dualtip.supervisor.estimation.scene import Figure, SceneEstimate
from dualtip.supervisor.estimation.sphere_size import sphere_size
from dualtip.supervisor.inputs.protocol import Scene
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.machine.hierarchy import new_task_contexts
from dualtip.supervisor.machine.screen import Screen
from dualtip.supervisor.registry import build_registry
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

ROOT = Path(__file__).resolve().parents[1]
RIG = load_model(RigConfig, ROOT / "config" / "rig.yaml")
R = 2.5e-6
H0 = 550e-9


def scene(*spheres) -> SceneEstimate:
    return SceneEstimate.from_map(Scene.model_validate({"spheres": [
        {"id": name, "position": position, "radius": R} for name, position in spheres]}),
        RIG.scene_estimate)


def test_the_map_seeds_every_figure_with_its_sigma_and_source():
    estimate = scene(("s1", [1e-6, 2e-6]), ("s2", [9e-6, 0.0, 2 * R + R]))
    config = RIG.scene_estimate
    assert estimate.centre("s1") == (1e-6, 2e-6, R)
    assert estimate.sigma("s1", 0.0) == pytest.approx(
        (config.map_sigma, config.map_sigma, config.map_radius_sigma))
    assert estimate.sigma("s2", 0.0)[2] == pytest.approx(config.map_sigma)
    assert (estimate.radius("s1"), estimate.radius_sigma("s1")) == (R, config.map_radius_sigma)
    assert set(estimate.sources("s1").values()) == {"map"}


def test_a_position_ages_by_the_drift_and_a_radius_does_not():
    estimate = scene(("s1", [0.0, 0.0]))
    estimate.measure("s1", 10.0, "alignment", x=(0.0, 5e-9), radius=(R, 20e-9))
    drift = RIG.scene_estimate.drift
    for age in (0.0, 100.0, 400.0):
        sx = estimate.sigma("s1", 10.0 + age)[0]
        assert sx ** 2 == pytest.approx(5e-9 ** 2 + drift ** 2 * age, rel=1e-3)
    assert estimate.radius_sigma("s1") == pytest.approx(20e-9 * 0.2e-6 / math.hypot(20e-9, 0.2e-6))
    assert estimate.sigma("s1", 400.0)[0] > estimate.sigma("s1", 10.0)[0]


def test_a_measurement_is_fused_by_inverse_variance_and_shrinks_sigma():
    estimate = scene(("s1", [0.0, 0.0]))
    estimate.measure("s1", 0.0, "alignment", x=(0.3e-6, 0.3e-6), y=(30e-9, 10e-9))
    x, y, _ = estimate.centre("s1")
    assert x == pytest.approx(0.15e-6), "two equal σ: the mean"
    assert y == pytest.approx(30e-9 / (1 + (10 / 300) ** 2))
    sx, sy, _ = estimate.sigma("s1", 0.0)
    assert sx == pytest.approx(0.3e-6 / math.sqrt(2)) and sy < 10e-9
    assert estimate.sources("s1") == {"x": "alignment", "y": "alignment", "z": "map",
                                      "radius": "map"}


def test_a_carried_sphere_moves_against_the_nanostage():
    """The nanostage moves the sample under the tips: +1 µm of stage is −1 µm of sphere."""
    estimate = scene(("s1", [2e-6, 3e-6]))
    estimate.pick("s1", (0.5e-6, 0.0, 0.0))
    assert estimate.centre("s1", (1.5e-6, -2e-6, -1e-6)) == pytest.approx((1e-6, 5e-6, R + 1e-6))
    with pytest.raises(ValueError, match="carried"):
        estimate.centre("s1")
    assert "s1" not in estimate.resting()
    estimate.put("s1", (1.5e-6, -2e-6, 0.0), 5.0, "placement", z=(R, 10e-9))
    assert estimate.centre("s1") == pytest.approx((1e-6, 5e-6, R))
    assert set(estimate.sources("s1").values()) - {"map"} == {"placement"}


def test_an_unknown_source_is_refused():
    with pytest.raises(ValueError, match="unknown source 'guess'"):
        Figure(0.0, 1e-9, "guess")


def test_the_radius_is_fitted_from_contact_points_against_its_prior():
    """Points of the facing hemisphere of a 2.4 µm sphere, the map saying 2.2 or 2.6 µm."""
    rng = np.random.default_rng(0)
    radius, centre = 2.4e-6, np.array([5e-6, 0.15e-6])
    angle = np.pi + rng.uniform(-1.0, 1.0, 14)
    amplitudes = rng.uniform(60e-9, 280e-9, 14)
    rho = np.sqrt((radius + amplitudes) ** 2 - (radius - H0) ** 2)
    xy = centre + np.column_stack([rho * np.cos(angle), rho * np.sin(angle)])
    points = np.column_stack([xy, amplitudes / 2])
    for prior in (2.2e-6, 2.6e-6):
        size = sphere_size(points, amplitudes + rng.normal(0.0, 2e-9, 14), H0, prior, 0.2e-6)
        assert abs(size.radius - radius) < 25e-9
        assert size.radius_sigma < 30e-9
        assert np.hypot(*(np.array(size.centre) - centre)) < 20e-9


# -- the updates, on a run context as the detectors see it --------------------------------


class Fit:
    """What the guide leaves in the task context for a tip (``y0`` in the tip's frame)."""

    def __init__(self, y0: float):
        self.y0, self.y0_std = y0, 2e-9


def context(place_on: str = "substrate") -> RunContext:
    spheres = Scene.model_validate({"spheres": [
        {"id": "s1", "position": [0.0, 0.0], "radius": R},
        {"id": "s2", "position": [20e-6, 0.0], "radius": R}]})
    from dualtip.supervisor.inputs.protocol import PickPlace

    task = PickPlace(kind="pick_place", sphere="s1", target=[10e-6, 0.0], place_on=place_on)
    run = RunContext(config=RIG, registry=build_registry(), setpoints={},
                     tasks=new_task_contexts([task], RIG.couplings, 150e-9),
                     scene=SceneEstimate.from_map(spheres, RIG.scene_estimate))
    return run


def contact_points(centre, radius=R):
    """Exact contact points of Tip I's exploration, in a frame whose origin is ``-centre``."""
    angle = np.pi + np.linspace(-0.9, 0.9, 12)
    amplitudes = np.linspace(60e-9, 280e-9, 12)
    rho = np.sqrt((radius + amplitudes) ** 2 - (radius - H0) ** 2)
    xy = np.column_stack([centre[0] + rho * np.cos(angle), centre[1] + rho * np.sin(angle)])
    return np.column_stack([xy, amplitudes / 2]), amplitudes


def test_tip_I_alignment_gives_x_from_the_contact_and_y_from_the_grasp_line():
    """Tip I's frame is −nanostage; its origin in the sample frame is the motorized stage
    plus the registration. The sphere is truly 0.4 µm off the map, at (0.4, −0.3) µm."""
    run = context()
    task = run.task
    motorized = (-6e-6, 0.5e-6)
    true = (0.4e-6, -0.3e-6)
    in_frame = (true[0] - motorized[0], true[1] - motorized[1])
    task.contact_points["I"] = contact_points(in_frame)
    task.fits["I"] = Fit(in_frame[1])
    amplitude = 80e-9
    contact_x = in_frame[0] - measurements.horizontal(R, H0, amplitude)
    measurements.aligned(run, "I", Contact(contact_x, in_frame[1], amplitude, 3.0), motorized)
    x, y, z = run.scene.centre("s1")
    assert (x, y) == pytest.approx(true, abs=3e-9)
    assert z == pytest.approx(R, abs=3e-9)
    sx, sy, _ = run.scene.sigma("s1", 3.0)
    assert sx < 20e-9 and sy < 10e-9, "σ shrinks from the map's 0.3 µm"
    assert run.scene.sources("s1") == dict.fromkeys(("x", "y", "z", "radius"), "alignment")
    assert task.frames["I"] == motorized


def test_the_grasp_centres_the_sphere_between_the_tips_and_carries_it():
    """Tip II's frame is registered on the sphere at its contact; squeezed, the sphere sits
    at the tips' midpoint."""
    run = context()
    task = run.task
    rho = measurements.horizontal(R, H0)
    task.frames["I"] = (-rho, 0.0)            # Tip I at x = −ρ with the nanostage at 0
    task.fits["II"] = Fit(0.0)
    task.contact_points["II"] = contact_points((-rho - 0.1e-6 + R, 0.0))
    run.scene.measure("s1", 0.0, "alignment", x=(0.0, 5e-9), y=(0.0, 5e-9))
    measurements.aligned(run, "II", Contact(-0.1e-6, 0.0, 0.0, 1.0), None)
    assert task.frames["II"][0] == pytest.approx(rho + 0.1e-6, abs=3e-9)
    # Tip II moves −x by 0.3 µm: it pushes the sphere 0.15 µm towards Tip I (half of it).
    measurements.gripped(run, (0.0, 0.0, 0.0), (0.0, 0.0), -0.4e-6, 2.0)
    assert run.scene.carried("s1")
    assert run.scene.centre("s1", (0.0, 0.0, 0.0))[0] == pytest.approx(-0.15e-6, abs=3e-9)
    assert run.scene.centre("s1", (-1e-6, 0.0, 0.0))[0] == pytest.approx(0.85e-6, abs=3e-9)


@pytest.mark.parametrize("place_on", ["substrate", "spheres"])
def test_a_placement_fixes_the_sphere_where_it_was_carried_or_in_the_pocket(place_on):
    run = context(place_on)
    scene_ = run.scene
    if place_on == "spheres":
        for name, (x, y) in (("a", (0.0, 2.898e-6)), ("b", (-2.51e-6, -1.449e-6)),
                             ("c", (2.51e-6, -1.449e-6))):
            scene_.spheres[name] = scene(("t", [x, y])).spheres["t"]
    scene_.pick("s1", (0.0, 0.0, 0.0))
    measurements.placed(run, (-0.2e-6, 0.1e-6, 0.0), 4.0)
    x, y, z = scene_.centre("s1")
    assert scene_.sources("s1")["x"] == "placement" and not scene_.carried("s1")
    if place_on == "substrate":
        assert (x, y, z) == pytest.approx((0.2e-6, -0.1e-6, R))
        assert scene_.sigma("s1", 4.0)[0] >= measurements.RELEASE_SIGMA
    else:
        assert (x, y) == pytest.approx((0.0, 0.0), abs=20e-9), "rolled into the pocket"
        assert z > 2 * R


def test_a_push_slides_the_sphere_along_the_spheres_it_meets():
    """Pushed along +x on y = 1 µm past where it touches s2 (at y = 0), it slides round it."""
    run = context()
    scene_ = run.scene
    scene_.measure("s1", 0.0, "alignment", x=(10e-6, 5e-9), y=(1e-6, 5e-9))
    scene_.spheres["s2"].centre[0].sigma = 10e-9
    scene_.spheres["s2"].centre[1].sigma = 10e-9
    reach = math.sqrt((2 * R) ** 2 - 1e-12)
    measurements.pushed(run, 10e-6, 20e-6 - reach + 0.3e-6, 5.0, 8e-9)
    x, y, _ = scene_.centre("s1")
    assert math.dist((x, y), (20e-6, 0.0)) == pytest.approx(2 * R, abs=1e-9)
    assert y > 1e-6, "slid up, away from s2's centre line"
    assert scene_.sources("s1")["x"] == "push"


def test_the_screen_shows_the_carried_estimate_and_the_resolved_target():
    run = context()
    signals = Signals()
    screen = Screen(run, signals)
    run.task.target = (10e-6, 0.0, R)
    run.scene.pick("s1", (0.0, 0.0, 0.0))
    signals.stage_x, signals.stage_y = -4e-6, 1e-6
    assert screen.sphere == pytest.approx((4e-6, -1e-6, R))
    assert screen.target == (10e-6, 0.0, R)


def test_a_second_alignment_counts_the_radius_prior_once():
    """The radius fit takes the scene's figure as its prior; its posterior replaces the
    figure. A sphere re-aligned with its radius known to 30 nm, the points exact for a
    radius 40 nm above it: the scene holds the fit's own value and σ — fused with the
    prior again it would sit nearer the prior with a σ ≈ 0.8 of the fit's."""
    run = context()
    task = run.task
    prior = run.scene.spheres["s1"].radius
    prior.value, prior.sigma = R, 30e-9
    truth = R + 40e-9
    points, amplitudes = contact_points((3e-6, 0.0), truth)
    task.contact_points["I"] = (points, amplitudes)
    task.fits["I"] = Fit(0.0)
    fit = sphere_size(points, amplitudes, H0, R, 30e-9)
    contact_x = 3e-6 - measurements.horizontal(truth, H0, 80e-9)
    measurements.aligned(run, "I", Contact(contact_x, 0.0, 80e-9, 3.0), (0.0, 0.0))
    assert run.scene.radius_sigma("s1") == pytest.approx(fit.radius_sigma, rel=1e-9)
    assert run.scene.radius("s1") == pytest.approx(fit.radius, rel=1e-12)
    assert abs(run.scene.radius("s1") - truth) <= 2 * run.scene.radius_sigma("s1")
    assert run.scene.sources("s1")["radius"] == "alignment"
