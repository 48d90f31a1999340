"""The virtual guide: contact-point collection, the sphere estimators and the y0 bound."""

import math

import numpy as np
import pytest
from dualtip.supervisor.estimation.sphere_fit import (
    ESTIMATORS,
    ContactPointCollector,
    FitRefused,
    GuideFit,
    Refusal,
    crlb_y0,
    crlb_y0_unknown_radius,
)
from hypothesis import given, settings
from hypothesis import strategies as st

A0 = 0.4e-6  # free amplitude, m
H0 = 0.55e-6  # tip height above the substrate, m
SIGMA = 2e-9  # amplitude noise rms, m
NM = 1e-9
SPHERE_FITS = ["algebraic", "geometric"]


def _window_amplitudes(n: int) -> np.ndarray:
    """n amplitudes spread over the 0.15–0.70·A0 window in a scrambled order (m)."""
    fractions = (np.arange(n) * 0.618034 + 0.3) % 1.0
    return A0 * (0.15 + 0.55 * fractions)


def _facing_angles(n: int, start: float = math.pi - 1.2, stop: float = math.pi + 0.7):
    """Directions from the centre to the tip over Tip I's (−x) hemisphere, asymmetric in y."""
    return np.linspace(start, stop, n)


def rig_points(centre_xy, radius, n, angles=None, amplitudes=None):
    """Contact points of the rig's geometry: tip at h0, amplitude the exact gap, z = A/2."""
    amps = _window_amplitudes(n) if amplitudes is None else amplitudes
    phi = _facing_angles(n) if angles is None else angles
    rho = np.sqrt((radius + amps) ** 2 - (radius - H0) ** 2)
    x = centre_xy[0] + rho * np.cos(phi)
    y = centre_xy[1] + rho * np.sin(phi)
    return np.column_stack([x, y, amps / 2]), amps


def sphere_points(centre, radius, n, amplitudes=None):
    """Points exactly on a sphere, at the heights z = A/2 of a thin slab, over the −x side."""
    amps = _window_amplitudes(n) if amplitudes is None else amplitudes
    z = amps / 2
    rho = np.sqrt(radius**2 - (z - centre[2]) ** 2)
    phi = _facing_angles(n)
    x = centre[0] + rho * np.cos(phi)
    y = centre[1] + rho * np.sin(phi)
    return np.column_stack([x, y, z]), amps


def fit(name, points, amplitudes, radius=2.5e-6, **overrides):
    return ESTIMATORS[name](points, amplitudes, nominal_radius=radius, tip_height=H0, **overrides)


# -- collector ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("fraction", "kept"),
    [
        pytest.param(0.15 * (1 - 1e-9), False, id="below-low"),
        pytest.param(0.15 * (1 + 1e-9), True, id="above-low"),
        pytest.param(0.70 * (1 - 1e-9), True, id="below-high"),
        pytest.param(0.70 * (1 + 1e-9), False, id="above-high"),
        pytest.param(1.0, False, id="free-oscillation"),
        pytest.param(0.05, False, id="pressing"),
    ],
)
def test_collector_keeps_only_the_intermittent_contact_window(fraction, kept):
    collector = ContactPointCollector(A0, n=3, spacing=0.3e-6)
    assert collector.offer(1e-6, 2e-6, fraction * A0) is kept
    assert len(collector.points) == int(kept)


@pytest.mark.parametrize(
    ("offset", "kept"),
    [
        pytest.param((0.99 * 0.3e-6, 0.0), False, id="closer-than-spacing"),
        pytest.param((1.01 * 0.3e-6, 0.0), True, id="farther-than-spacing"),
        pytest.param((0.2e-6, 0.2e-6), False, id="diagonal-closer"),
        pytest.param((0.25e-6, 0.2e-6), True, id="diagonal-farther"),
    ],
)
def test_collector_keeps_only_points_spaced_from_kept_ones(offset, kept):
    collector = ContactPointCollector(A0, n=3, spacing=0.3e-6)
    assert collector.offer(0.0, 0.0, 0.1e-6)
    assert collector.offer(offset[0], offset[1], 0.1e-6) is kept


def test_collector_rejects_a_point_near_an_earlier_kept_one():
    collector = ContactPointCollector(A0, n=3, spacing=0.3e-6)
    assert collector.offer(0.0, 0.0, 0.1e-6)
    assert collector.offer(1e-6, 0.0, 0.1e-6)
    assert not collector.offer(0.1e-6, 0.0, 0.1e-6)
    assert collector.offer(0.5e-6, 0.0, 0.1e-6)


def test_collector_spacing_is_a_3d_distance_including_z():
    collector = ContactPointCollector(A0, n=3, spacing=0.05e-6)
    assert collector.offer(0.0, 0.0, 0.07e-6)
    # Same x–y, z differs by (0.27 − 0.07)/2 = 0.1 µm ≥ spacing.
    assert collector.offer(0.0, 0.0, 0.27e-6)
    # Same x–y, z differs by 0.01 µm from the first point.
    assert not collector.offer(0.0, 0.0, 0.09e-6)


def test_collector_records_z_as_half_the_amplitude():
    collector = ContactPointCollector(A0, n=2, spacing=0.1e-6)
    collector.offer(1e-6, -2e-6, 0.2e-6)
    np.testing.assert_array_equal(collector.points, [[1e-6, -2e-6, 0.1e-6]])
    np.testing.assert_array_equal(collector.amplitudes, [0.2e-6])


def test_collector_is_ready_after_n_points_and_keeps_collecting():
    collector = ContactPointCollector(A0, n=3, spacing=0.1e-6)
    readiness = []
    for i in range(5):
        assert collector.offer(i * 0.2e-6, 0.0, 0.1e-6)
        readiness.append(collector.ready)
    assert readiness == [False, False, True, True, True]
    assert collector.points.shape == (5, 3)
    collector.reset()
    assert not collector.ready
    assert collector.points.shape == (0, 3)


@pytest.mark.parametrize(
    "position",
    [pytest.param((math.nan, 0.0), id="nan-x"), pytest.param((0.0, math.inf), id="inf-y")],
)
def test_collector_rejects_non_finite_positions(position):
    collector = ContactPointCollector(A0, n=2, spacing=0.1e-6)
    assert not collector.offer(*position, 0.1e-6)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-2e-6, 2e-6), st.floats(-2e-6, 2e-6), st.floats(0.0, A0, exclude_min=True)
        ),
        max_size=60,
    )
)
def test_kept_points_are_in_the_window_and_pairwise_spaced(offers):
    spacing = 0.3e-6
    collector = ContactPointCollector(A0, n=12, spacing=spacing)
    for x, y, amplitude in offers:
        collector.offer(x, y, amplitude)
    amps = collector.amplitudes
    assert np.all((amps >= 0.15 * A0) & (amps <= 0.70 * A0))
    points = collector.points
    gaps = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    assert np.all(gaps[~np.eye(len(points), dtype=bool)] >= spacing * (1 - 1e-12))


def _einsum_near(points: np.ndarray, x: float, y: float, z: float, spacing_sq: float) -> bool:
    """The reference decision: NumPy's nearest squared distance below ``spacing²``."""
    gaps = points - (x, y, z)
    return float(np.einsum("ij,ij->i", gaps, gaps).min()) < spacing_sq


@pytest.mark.parametrize("count", [1, 2, 3, 12, 24, 64, 65, 150])
def test_collector_spacing_decision_is_einsums_to_the_bit_even_at_ties(count):
    rng = np.random.default_rng(count)
    for trial in range(150):
        scale = 10.0 ** rng.uniform(-8, -5)
        kept = rng.normal(size=(count, 3)) * scale
        if trial % 2:  # on a coarse grid: equal gaps, equal squares
            kept = np.round(kept / scale * 4) / 4 * scale
        collector = ContactPointCollector(A0, n=count, spacing=0.0)
        for px, py, _ in kept.tolist():
            collector.offer(px, py, 0.3 * A0)  # z is overwritten below, storage is what counts
        collector._points[:count] = kept
        collector._kept[:] = [tuple(p) for p in kept.tolist()]
        x, y, z = (float(v) for v in rng.normal(size=3) * scale)
        if trial % 3 == 0:
            x, y = float(kept[count // 2, 0]), float(kept[count // 2, 1])
        gaps = kept - (x, y, z)
        nearest = float(np.einsum("ij,ij->i", gaps, gaps).min())
        for spacing_sq in (nearest, np.nextafter(nearest, math.inf),
                           np.nextafter(nearest, -math.inf), float(rng.uniform(0, 2)) * nearest):
            collector._spacing_sq = spacing_sq = float(spacing_sq)
            assert collector._near_any(x, y, z) is _einsum_near(kept, x, y, z, spacing_sq)


def test_collector_points_handed_out_never_change_and_cannot_be_written():
    collector = ContactPointCollector(A0, n=2, spacing=0.1e-6)
    collector.offer(0.0, 0.0, 0.1e-6)
    collector.offer(1e-6, 0.0, 0.2e-6)
    points, amplitudes, times = collector.points, collector.amplitudes, collector.times
    for array in (points, amplitudes, times):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0
    for i in range(3):  # grows past n
        collector.offer(2e-6 + i * 1e-6, 0.0, 0.25e-6)
    collector.reset()
    collector.offer(5e-6, 5e-6, 0.15e-6)
    np.testing.assert_array_equal(points, [[0.0, 0.0, 0.05e-6], [1e-6, 0.0, 0.1e-6]])
    np.testing.assert_array_equal(amplitudes, [0.1e-6, 0.2e-6])
    np.testing.assert_array_equal(collector.points, [[5e-6, 5e-6, 0.075e-6]])


# -- estimators recover known spheres -------------------------------------------------------

SPHERES = [
    pytest.param((1.0e-6, -0.5e-6, 2.5e-6 - H0), 2.5e-6, id="R2.5-physical-centre"),
    pytest.param((-3.0e-6, 4.0e-6, 2.0e-6 - H0), 2.0e-6, id="R2-physical-centre"),
    pytest.param((0.0, 1.5e-6, 0.08e-6), 3.0e-6, id="R3-equator-in-slab"),
    pytest.param((2.0e-6, 0.7e-6, 5.3e-6), 5.6e-6, id="apparent-sphere-of-the-rig"),
]


@pytest.mark.parametrize("name", SPHERE_FITS)
@pytest.mark.parametrize(("centre", "radius"), SPHERES)
def test_sphere_fits_recover_a_sphere_through_the_points(name, centre, radius):
    points, amps = sphere_points(centre, radius, n=12)
    result = fit(name, points, amps)
    assert isinstance(result, GuideFit)
    assert result.estimator == name
    assert result.n_points == 12
    assert abs(result.y0 - centre[1]) < 1 * NM
    assert result.y0 == result.centre[1]
    assert abs(result.radius - radius) < 1 * NM
    assert result.residual_rms < 1e-3 * NM


@pytest.mark.parametrize(
    ("centre_xy", "radius"),
    [
        pytest.param((1.0e-6, -0.5e-6), 2.5e-6, id="R2.5"),
        pytest.param((-3.0e-6, 4.0e-6), 2.0e-6, id="R2"),
        pytest.param((0.0, 1.5e-6), 3.0e-6, id="R3"),
    ],
)
def test_known_radius_recovers_the_centre_from_the_amplitude_model(centre_xy, radius):
    points, amps = rig_points(centre_xy, radius, n=12)
    result = fit("known_radius", points, amps, radius=radius)
    assert abs(result.y0 - centre_xy[1]) < 1 * NM
    assert abs(result.centre[0] - centre_xy[0]) < 1 * NM
    assert result.centre[2] == pytest.approx(radius - H0)
    assert result.radius == radius


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_a_flat_slab_of_equal_amplitudes_still_gives_y0(name):
    """All z equal: the centre's z is undetermined, y0 is not, so no refusal."""
    centre_xy, radius = (1.0e-6, -0.5e-6), 2.5e-6
    points, amps = rig_points(centre_xy, radius, n=10, amplitudes=np.full(10, 0.1e-6))
    assert abs(fit(name, points, amps, radius=radius).y0 - centre_xy[1]) < 1 * NM


@pytest.mark.parametrize(
    ("name", "n"),
    [
        pytest.param("algebraic", 5, id="algebraic-5"),
        pytest.param("geometric", 5, id="geometric-5"),
        pytest.param("known_radius", 4, id="known_radius-4"),
    ],
)
def test_estimators_work_from_their_minimum_point_count(name, n):
    centre = (1.0e-6, -0.5e-6, 2.5e-6 - H0)
    if name == "known_radius":
        points, amps = rig_points(centre[:2], 2.5e-6, n)
    else:
        points, amps = sphere_points(centre, 2.5e-6, n)
    assert abs(fit(name, points, amps).y0 - centre[1]) < 1 * NM


def test_geometric_fit_lowers_the_orthogonal_residual_of_the_algebraic_one():
    rng = np.random.default_rng(3)
    points, amps = sphere_points((1.0e-6, -0.5e-6, 2.5e-6 - H0), 2.5e-6, n=20)
    noisy = points + rng.normal(0.0, SIGMA, points.shape)
    orthogonal_rms = {}
    for name in SPHERE_FITS:
        result = fit(name, noisy, amps)
        distances = np.linalg.norm(noisy - result.centre, axis=1) - result.radius
        orthogonal_rms[name] = math.sqrt(np.mean(distances**2))
        assert result.residual_rms == pytest.approx(orthogonal_rms[name], rel=1e-9)
    assert orthogonal_rms["geometric"] < orthogonal_rms["algebraic"]


def test_known_radius_standard_error_is_residual_variance_times_inverse_information():
    """y0_std = s·sqrt((JᵀJ)⁻¹)[1,1] with s² = Σr²/(k − 2): the Cramér–Rao bound with σ
    replaced by the residual estimate s (J barely moves between true and fitted centre)."""
    rng = np.random.default_rng(7)
    centre_xy, radius, n = (1.0e-6, -0.5e-6), 2.5e-6, 30
    points, amps = rig_points(centre_xy, radius, n)
    noisy = amps + rng.normal(0.0, SIGMA, n)
    result = fit("known_radius", points, noisy, radius=radius)
    residual_std = result.residual_rms * math.sqrt(n / (n - 2))
    bound = crlb_y0(points, centre_xy, radius, H0, residual_std)
    assert result.y0_std == pytest.approx(bound, rel=1e-2)
    assert 0.5 * SIGMA < result.residual_rms < 2 * SIGMA


# -- estimators refuse ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "n"),
    [
        pytest.param("algebraic", 4, id="algebraic-4"),
        pytest.param("geometric", 4, id="geometric-4"),
        pytest.param("known_radius", 3, id="known_radius-3"),
    ],
)
def test_estimators_refuse_too_few_points(name, n):
    points, amps = rig_points((0.0, 0.0), 2.5e-6, n)
    with pytest.raises(FitRefused) as refused:
        fit(name, points, amps)
    assert refused.value.reason is Refusal.TOO_FEW_POINTS


def _on_line(direction):
    amps = _window_amplitudes(10)
    along = np.linspace(-1.5e-6, 1.5e-6, 10)
    xy = np.outer(along, direction) + np.array([-2e-6, 0.3e-6])
    return np.column_stack([xy, amps / 2]), amps


DEGENERATE = {
    "collinear-along-x": _on_line((1.0, 0.0)),
    "collinear-along-y": _on_line((0.0, 1.0)),
    "collinear-slanted": _on_line((0.6, 0.8)),
    "coincident": (np.tile([-2e-6, 0.3e-6, 0.05e-6], (10, 1)), np.full(10, 0.1e-6)),
}


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
@pytest.mark.parametrize("case", sorted(DEGENERATE))
def test_estimators_refuse_collinear_or_coincident_points(name, case):
    points, amps = DEGENERATE[case]
    with pytest.raises(FitRefused) as refused:
        fit(name, points, amps)
    assert refused.value.reason is Refusal.Y0_ILL_DETERMINED


def test_known_radius_refuses_exact_points_on_a_line():
    """Consistent amplitudes on a slanted line: the centre's mirror image through the line
    fits them exactly too, so y0 is ambiguous however small the residual."""
    centre_xy = np.array([0.0, 0.0])
    xy = np.outer(np.linspace(-0.4e-6, 0.4e-6, 10), (0.6, 0.8)) + np.array([-1.9e-6, 0.0])
    gap = np.sqrt(np.sum((xy - centre_xy) ** 2, axis=1) + (2.5e-6 - H0) ** 2) - 2.5e-6
    with pytest.raises(FitRefused) as refused:
        fit("known_radius", np.column_stack([xy, gap / 2]), gap)
    assert refused.value.reason is Refusal.Y0_ILL_DETERMINED


@pytest.mark.parametrize("name", SPHERE_FITS)
def test_sphere_fits_refuse_an_arc_too_short_to_show_curvature(name):
    """±1° of arc: y0 hinges on nanometre curvature, below the noise floor."""
    angles = math.pi + np.deg2rad(np.linspace(-1.0, 1.0, 8))
    points, amps = rig_points((1.0e-6, -0.5e-6), 2.5e-6, n=8, angles=angles)
    with pytest.raises(FitRefused) as refused:
        fit(name, points, amps)
    assert refused.value.reason is Refusal.Y0_ILL_DETERMINED


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_estimators_refuse_when_y0_error_exceeds_the_limit(name):
    points, amps = rig_points((1.0e-6, -0.5e-6), 2.5e-6, n=12)
    with pytest.raises(FitRefused) as refused:
        fit(name, points, amps, max_y0_std=0.1 * NM)
    assert refused.value.reason is Refusal.Y0_ILL_DETERMINED


@pytest.mark.parametrize("name", SPHERE_FITS)
@pytest.mark.parametrize(
    ("radius", "bounds"),
    [
        pytest.param(12e-6, {}, id="above-default-max"),
        pytest.param(0.4e-6, {}, id="below-default-min"),
        pytest.param(2.5e-6, {"max_radius": 2e-6}, id="above-configured-max"),
    ],
)
def test_sphere_fits_refuse_implausible_radius(name, radius, bounds):
    points, amps = sphere_points((0.0, 0.0, 0.08e-6), radius, n=12)
    with pytest.raises(FitRefused) as refused:
        fit(name, points, amps, **bounds)
    assert refused.value.reason is Refusal.RADIUS_IMPLAUSIBLE


@pytest.mark.parametrize(
    ("radius", "bounds"),
    [
        pytest.param(12e-6, {}, id="above-default-max"),
        pytest.param(0.4e-6, {}, id="below-default-min"),
        pytest.param(2.5e-6, {"min_radius": 3e-6}, id="below-configured-min"),
    ],
)
def test_known_radius_refuses_an_implausible_nominal_radius(radius, bounds):
    points, amps = rig_points((0.0, 0.0), 2.5e-6, n=12)
    with pytest.raises(FitRefused) as refused:
        fit("known_radius", points, amps, radius=radius, **bounds)
    assert refused.value.reason is Refusal.RADIUS_IMPLAUSIBLE


@pytest.mark.parametrize(
    "known",
    [
        pytest.param({"tip_height": H0}, id="no-radius"),
        pytest.param({"nominal_radius": 2.5e-6}, id="no-tip-height"),
    ],
)
def test_known_radius_refuses_without_its_priors(known):
    points, amps = rig_points((0.0, 0.0), 2.5e-6, n=12)
    with pytest.raises(FitRefused) as refused:
        ESTIMATORS["known_radius"](points, amps, **known)
    assert refused.value.reason is Refusal.MISSING_PRIOR


# -- Cramér–Rao bound ----------------------------------------------------------------------

CENTRE_XY, RADIUS = (1.0e-6, -0.5e-6), 2.5e-6


def test_bound_decreases_as_points_are_added():
    points, _ = rig_points(CENTRE_XY, RADIUS, n=30)
    bounds = [crlb_y0(points[:k], CENTRE_XY, RADIUS, H0, SIGMA) for k in range(3, 31)]
    assert np.all(np.diff(bounds) <= 0)
    assert bounds[-1] < 0.5 * bounds[0]


@pytest.mark.parametrize("bound", [crlb_y0, crlb_y0_unknown_radius], ids=["known-R", "unknown-R"])
def test_bound_scales_linearly_with_sigma(bound):
    points, _ = rig_points(CENTRE_XY, RADIUS, n=12)
    one = bound(points, CENTRE_XY, RADIUS, H0, SIGMA)
    assert bound(points, CENTRE_XY, RADIUS, H0, 3 * SIGMA) == pytest.approx(3 * one, rel=1e-12)


def test_not_knowing_the_radius_never_tightens_the_bound():
    points, _ = rig_points(CENTRE_XY, RADIUS, n=12)
    known = crlb_y0(points, CENTRE_XY, RADIUS, H0, SIGMA)
    assert crlb_y0_unknown_radius(points, CENTRE_XY, RADIUS, H0, SIGMA) >= known


def test_bound_matches_the_closed_form_for_a_cross_of_points():
    """Four tips at horizontal distance rho around the centre, on the axes: the information on
    cy is 2 (rho/D)² / σ², with D the tip–centre distance, so the bound is σ D / (rho √2)."""
    rho = 1.8e-6
    points = np.array(CENTRE_XY) + rho * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
    reach = math.hypot(rho, RADIUS - H0)
    expected = SIGMA * reach / (rho * math.sqrt(2))
    assert crlb_y0(points, CENTRE_XY, RADIUS, H0, SIGMA) == pytest.approx(expected, rel=1e-12)


def test_bound_is_infinite_for_a_single_point():
    points, _ = rig_points(CENTRE_XY, RADIUS, n=1)
    assert crlb_y0(points, CENTRE_XY, RADIUS, H0, SIGMA) == math.inf


def test_known_radius_error_attains_the_bound_in_monte_carlo():
    rng = np.random.default_rng(2024)
    points, amps = rig_points(CENTRE_XY, RADIUS, n=12)
    errors = []
    for _ in range(300):
        noisy = amps + rng.normal(0.0, SIGMA, len(amps))
        measured = np.column_stack([points[:, :2], noisy / 2])
        errors.append(fit("known_radius", measured, noisy, radius=RADIUS).y0 - CENTRE_XY[1])
    rms = math.sqrt(np.mean(np.square(errors)))
    bound = crlb_y0(points, CENTRE_XY, RADIUS, H0, SIGMA)
    assert 0.8 * bound < rms < 1.3 * bound


# -- the amplitude read through the identified curve ----------------------------------------


def _curve():
    """A test curve that is not A = gap: the amplitude runs 20 % steeper, from 30 nm at touch."""
    from dualtip.supervisor.estimation.amplitude import AmplitudeCurve

    gaps = np.linspace(-50 * NM, 400 * NM, 200)
    return AmplitudeCurve(30 * NM + 1.2 * (gaps + 50 * NM), gaps)


@pytest.mark.parametrize("name", ["known_radius", *SPHERE_FITS])
def test_estimators_read_the_amplitudes_as_the_gaps_of_the_curve(name):
    """Points whose gaps are the rig geometry's; their amplitudes are the curve's at those
    gaps. Through the curve the fit is the one of the gaps themselves; read as gaps, the
    amplitudes would give another."""
    curve = _curve()
    points, gaps = rig_points(CENTRE_XY, RADIUS, n=12)
    amplitudes = curve.amplitude(gaps)
    through = fit(name, points, amplitudes, radius=RADIUS, curve=curve)
    direct = fit(name, points, gaps, radius=RADIUS)
    assert through.y0 == pytest.approx(direct.y0, abs=0.01 * NM)
    assert through.radius == pytest.approx(direct.radius, abs=0.1 * NM)
    if name == "known_radius":
        naive = fit(name, points, amplitudes, radius=RADIUS)
        assert abs(naive.centre[0] - CENTRE_XY[0]) > 10 * NM


def test_a_steeper_curve_tightens_the_bound_by_its_slope():
    points, _ = rig_points(CENTRE_XY, RADIUS, n=12)
    one = crlb_y0(points, CENTRE_XY, RADIUS, H0, SIGMA)
    assert crlb_y0(points, CENTRE_XY, RADIUS, H0, SIGMA, slope=2.0) == pytest.approx(one / 2)
    slopes = np.full(12, 0.5)
    assert crlb_y0_unknown_radius(points, CENTRE_XY, RADIUS, H0, SIGMA, slopes) == pytest.approx(
        2 * crlb_y0_unknown_radius(points, CENTRE_XY, RADIUS, H0, SIGMA))
