"""The virtual guide on y: contact points and the sphere fits that give the grasp line (Eq. 5–7).

While the operator explores the facing hemisphere of a sphere in tapping mode,
`ContactPointCollector` keeps contact points ``(x, y, z = A/2)`` whose amplitude ``A`` lies in
the intermittent-contact window and which are at least ``spacing`` apart. An estimator from
`ESTIMATORS` then fits the sphere and returns a `GuideFit`; only its grasp line ``y0`` (the
centre's y) is used, because every point lies on one side of the sphere and ``x0`` is poorly
conditioned. All lengths are in metres.

What each estimator does with z. The z of a point is half its amplitude, counted from the tip
plane ``h0``: every point lies in a slab about 0.1 µm thick, so the centre's z is always poorly
conditioned. That is not a reason to refuse; the estimators refuse only when ``y0`` itself is
poorly determined (its own standard error, computed per parameter).

The amplitude is not the gap. Every estimator takes the tip's identified amplitude curve
(``curve``, a ``dualtip.supervisor.estimation.amplitude.AmplitudeCurve``, measured on the
approach to the substrate) and reads each amplitude as the gap the curve gives: Eq. 6's
``z = A/2`` becomes half that gap, and ``known_radius``'s residual compares the gap, not the
amplitude. Without a curve (synthetic points, a recording without an approach) the
amplitude is taken as the gap (`gaps`).

- ``algebraic`` (Eq. 7) and ``geometric`` (its orthogonal-distance refinement) leave the
  centre's z free. On the rig the horizontal distance from tip to centre grows with ``A``; a
  sphere with a free centre z absorbs that growth (the band of a sphere widens towards its
  equator), which fixing z would turn into misfit. Their centre z and radius are therefore
  apparent ones, not the object's (on the rig several µm larger than ``R``); the radius check
  applies to this fitted radius.
- ``known_radius`` uses the amplitude model itself (nominal radius ``R``, tip height ``h0``);
  it ignores the points' z and reports the physical centre, at ``R − h0`` above the tip plane.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # scipy is imported by the fits that use it: start-up stays fast
    from scipy.optimize import OptimizeResult

__all__ = [
    "ESTIMATORS",
    "MAX_RADIUS",
    "MAX_Y0_STD",
    "MIN_RADIUS",
    "NOISE_FLOOR",
    "ContactPointCollector",
    "Estimator",
    "FitRefused",
    "GuideFit",
    "Refusal",
    "algebraic",
    "crlb_y0",
    "crlb_y0_unknown_radius",
    "drifting",
    "drifting_priors",
    "gaps",
    "geometric",
    "known_radius",
]

MIN_RADIUS = 0.5e-6
"""Smallest plausible fitted sphere radius (m)."""
MAX_RADIUS = 10e-6
"""Largest plausible fitted sphere radius (m)."""
MAX_Y0_STD = 0.1e-6
"""Largest acceptable standard error of y0 (m): beyond it the guide would mislead the operator."""
NOISE_FLOOR = 2e-9
"""Residual rms (m) assumed at least when judging whether y0 is determined (the rig's amplitude
noise): a perfect fit of a few nearly degenerate points does not prove y0 is known."""

_MIN_XY_ASPECT = 1e-3
"""Minor over major rms axis of the points' x–y cloud below which they count as collinear."""
_NULL_RTOL = 1e-10
"""Singular values of a column-equilibrated Jacobian below this fraction of the largest one
span its null space."""
_NULL_COMPONENT = 1e-5
"""A parameter whose unit direction has a larger component along the null space is undetermined."""


class ContactPointCollector:
    """Keeps the contact points of an exploration (Eq. 5–6), ``n`` of them before a fit.

    A point ``(x, y, z = A/2)`` is kept when ``low·A0 ≤ A ≤ high·A0`` (intermittent contact,
    neither free oscillation nor pressing) and its 3-D distance to every kept point is at least
    ``spacing`` (m), with the time ``t`` (s) it was taken at (`times`: what a drift model
    needs). `offer` runs on every tick, so it rejects with plain float comparisons (the
    amplitude window, then the last kept point) before it looks at the others, whose
    distances it computes in plain floats too, to the bit as NumPy's ``einsum`` does
    (`_SCAN_MAX`); it stores into arrays for ``n`` points allocated when the first is kept
    (not on the cold tick that enters the exploration), and storage doubles if the
    exploration goes on past ``n`` (e.g. after a refused fit). The kept points are handed
    out as read-only views, not copies: a kept row is never written again (a `reset` starts
    new storage, as a growth does).
    """

    __slots__ = (
        "_amplitudes",
        "_count",
        "_high",
        "_kept",
        "_low",
        "_points",
        "_spacing_sq",
        "_times",
        "n",
    )

    def __init__(
        self, free_amplitude: float, n: int, spacing: float, low: float = 0.15, high: float = 0.70
    ) -> None:
        if free_amplitude <= 0 or n < 1 or spacing < 0 or not 0 <= low < high:
            raise ValueError(
                "need free_amplitude > 0, n >= 1, spacing >= 0 and 0 <= low < high; got "
                f"{free_amplitude=}, {n=}, {spacing=}, {low=}, {high=}"
            )
        self.n = n
        self._low = low * free_amplitude
        self._high = high * free_amplitude
        self._spacing_sq = spacing * spacing
        self._count = 0
        self._storage()

    def _storage(self) -> None:
        """No point kept, and no storage yet (`_grow` allocates it)."""
        self._points = _NO_POINTS
        self._amplitudes = self._times = _NO_VALUES
        self._kept: list[tuple[float, float, float]] = []
        """The kept points as float triples (m), most recent last, for `_near_any`."""

    def offer(self, x: float, y: float, amplitude: float, t: float = math.nan) -> bool:
        """Keep the tip position ``(x, y)`` (m) at ``amplitude`` (m), taken at time ``t`` (s;
        nan if unknown), as a contact point if it qualifies; return whether it was kept."""
        if not self._low <= amplitude <= self._high:
            return False
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        z = 0.5 * amplitude
        count = self._count
        if count and (self._near_last(x, y, z) or self._near_any(x, y, z)):
            return False
        if count == len(self._amplitudes):
            self._grow()
        point = (x, y, z)
        self._points[count] = point
        self._amplitudes[count] = amplitude
        self._times[count] = t
        self._kept.append(point)
        self._count = count + 1
        return True

    def _near_last(self, x: float, y: float, z: float) -> bool:
        """Whether ``(x, y, z)`` is closer than ``spacing`` to the last kept point: the tip
        moves continuously, so this float-only test settles most rejections."""
        last_x, last_y, last_z = self._kept[-1]
        dx, dy, dz = x - last_x, y - last_y, z - last_z
        return dx * dx + dy * dy + dz * dz < self._spacing_sq

    def _near_any(self, x: float, y: float, z: float) -> bool:
        """Whether ``(x, y, z)`` is closer than ``spacing`` to a kept point.

        Each squared distance is the one ``einsum("ij,ij->i", gaps, gaps)`` gives for the
        gaps ``points − (x, y, z)``, to the bit: NumPy sums the three squares as ``(dx² +
        dz²) + dy²`` (tests/test_guide.py checks it against einsum, ties too), so the decision is
        the one of comparing their minimum with ``spacing²``. Up to `_SCAN_MAX` points in
        plain floats (a cold tick's einsum costs ≈ 100 µs), the most recent first; beyond,
        one einsum."""
        spacing_sq = self._spacing_sq
        count = self._count
        if count > _SCAN_MAX:
            gaps = self._points[:count] - (x, y, z)
            return float(np.einsum("ij,ij->i", gaps, gaps).min()) < spacing_sq
        for px, py, pz in reversed(self._kept):
            dx, dy, dz = px - x, py - y, pz - z
            if (dx * dx + dz * dz) + dy * dy < spacing_sq:
                return True
        return False

    def _grow(self) -> None:
        """Storage for ``n`` points, or twice the kept ones, with those copied in."""
        count = self._count
        size = max(self.n, 2 * count)
        points, amplitudes, times = np.empty((size, 3)), np.empty(size), np.empty(size)
        points[:count] = self._points[:count]
        amplitudes[:count] = self._amplitudes[:count]
        times[:count] = self._times[:count]
        self._points, self._amplitudes, self._times = points, amplitudes, times

    @property
    def count(self) -> int:
        """How many points are kept."""
        return self._count

    @property
    def ready(self) -> bool:
        """Whether ``n`` points have been kept."""
        return self._count >= self.n

    @property
    def points(self) -> np.ndarray:
        """The kept points, shape (k, 3), m (read-only; later points do not change it)."""
        return _frozen(self._points[: self._count])

    @property
    def amplitudes(self) -> np.ndarray:
        """The amplitudes of the kept points, shape (k,), m (read-only, as `points`)."""
        return _frozen(self._amplitudes[: self._count])

    @property
    def times(self) -> np.ndarray:
        """When each kept point was taken, shape (k,), s (read-only, as `points`; nan where
        not given)."""
        return _frozen(self._times[: self._count])

    def reset(self) -> None:
        """Forget every kept point (a new exploration); the points handed out stay as they
        were."""
        self._count = 0
        self._storage()


_SCAN_MAX = 64
"""Most kept points `ContactPointCollector._near_any` compares in plain floats (≈ 0.2 µs
each); beyond, one NumPy ``einsum`` is cheaper."""


_NO_POINTS = np.empty((0, 3))
_NO_VALUES = np.empty(0)


def _frozen(view: np.ndarray) -> np.ndarray:
    """``view`` made read-only."""
    view.flags.writeable = False
    return view


@dataclass(frozen=True, slots=True)
class GuideFit:
    """A fitted sphere and the grasp line it gives; lengths in m.

    ``centre`` is in the points' frame (z counted from the tip plane); ``y0`` is the centre's y;
    ``residual_rms`` is the rms of the estimator's residuals (distances, m); ``y0_std`` is the
    estimator's own standard error of ``y0`` (residual variance × (JᵀJ)⁻¹ at the solution).
    """

    centre: tuple[float, float, float]
    radius: float
    y0: float
    residual_rms: float
    y0_std: float
    estimator: str
    n_points: int


class Refusal(StrEnum):
    """Why an estimator gave no grasp line."""

    TOO_FEW_POINTS = "too few points"
    Y0_ILL_DETERMINED = "y0 ill-determined"
    RADIUS_IMPLAUSIBLE = "radius implausible"
    MISSING_PRIOR = "nominal radius or tip height missing"
    NOT_CONVERGED = "fit did not converge"


class FitRefused(Exception):
    """An estimator declined to give a grasp line; ``reason`` says why, ``detail`` the numbers."""

    def __init__(self, reason: Refusal, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else str(reason))
        self.reason = reason
        self.detail = detail

    def __reduce__(self):
        """Pickled with its reason and detail (a fit run in a helper process refuses so)."""
        return type(self), (self.reason, self.detail)


@dataclass(frozen=True, slots=True)
class _Solution:
    """An estimator's raw result before the plausibility checks (lengths in m)."""

    centre: tuple[float, float, float]
    radius: float
    residual_rms: float
    y0_std: float
    y0_std_floor: float
    """y0's standard error had the residual rms been at least `NOISE_FLOOR`."""


Estimator = Callable[..., GuideFit]
"""A guide estimator: ``fit(points, amplitudes, **known) -> GuideFit``."""


def algebraic(
    points: np.ndarray,
    amplitudes: np.ndarray,
    *,
    nominal_radius: float | None = None,
    tip_height: float | None = None,
    curve=None,
    min_radius: float = MIN_RADIUS,
    max_radius: float = MAX_RADIUS,
    max_y0_std: float = MAX_Y0_STD,
    noise_floor: float = NOISE_FLOOR,
    **_known: object,
) -> GuideFit:
    """Eq. 7: fit ``x²+y²+z² − Ca x − Cb y − Cc z + Cd = 0`` to the points by linear least
    squares; centre ``(Ca, Cb, Cc)/2``, ``y0 = Cb/2``.

    The data are centred and scaled before `numpy.linalg.lstsq` (no normal equations are
    inverted). If the points' z are all equal the minimum-norm solution puts the centre in
    their plane. ``residual_rms`` is the orthogonal distance ``|p − c| − r``; ``y0_std`` comes
    from the algebraic residual and the design matrix. Needs at least 5 points (4 coefficients
    and one degree of freedom for the residual). ``nominal_radius``, ``tip_height`` and
    the other knowns are not used; with a ``curve`` the points' z is half the gap of their
    amplitude.
    """
    xyz = _half_gaps(_checked_points(points, amplitudes, n_params=4), amplitudes, curve)
    solution = _algebraic_solution(xyz, noise_floor)
    return _accepted(solution, "algebraic", len(xyz), min_radius, max_radius, max_y0_std)


def geometric(
    points: np.ndarray,
    amplitudes: np.ndarray,
    *,
    nominal_radius: float | None = None,
    tip_height: float | None = None,
    curve=None,
    min_radius: float = MIN_RADIUS,
    max_radius: float = MAX_RADIUS,
    max_y0_std: float = MAX_Y0_STD,
    noise_floor: float = NOISE_FLOOR,
    **_known: object,
) -> GuideFit:
    """Orthogonal-distance sphere fit: minimise ``Σ (|p_i − c| − r)²`` over ``(c, r)`` with
    `scipy.optimize.least_squares`, started from the algebraic solution.

    The centre's z stays free (see the module docstring): it absorbs how the tip–centre
    distance grows with the amplitude, and its poor conditioning does not leak into ``y0``,
    which is judged by its own standard error. Needs at least 5 points. ``nominal_radius``,
    ``tip_height`` and the other knowns are not used; with a ``curve`` the points' z is half
    the gap of their amplitude.
    """
    xyz = _half_gaps(_checked_points(points, amplitudes, n_params=4), amplitudes, curve)
    start = _algebraic_solution(xyz, noise_floor)
    solution = _geometric_solution(xyz, start, noise_floor)
    return _accepted(solution, "geometric", len(xyz), min_radius, max_radius, max_y0_std)


def known_radius(
    points: np.ndarray,
    amplitudes: np.ndarray,
    *,
    nominal_radius: float | None = None,
    tip_height: float | None = None,
    curve=None,
    min_radius: float = MIN_RADIUS,
    max_radius: float = MAX_RADIUS,
    max_y0_std: float = MAX_Y0_STD,
    noise_floor: float = NOISE_FLOOR,
    **_known: object,
) -> GuideFit:
    """Fit the centre ``(cx, cy)`` of a sphere of known radius ``R`` resting on the substrate,
    from the gap ``g_i`` each amplitude means (`gaps`: through the ``curve``) between the tip
    point ``(x_i, y_i, h0)`` and its surface.

    The residual is the gap one, ``sqrt((x_i−cx)² + (y_i−cy)² + (R−h0)²) − R − g_i`` (m): the
    maximum-likelihood fit under Gaussian gap noise (amplitude noise over the curve's slope,
    the model of `crlb_y0`); its zero set is the horizontal distance ``rho_i = sqrt((R +
    g_i)² − (R − h0)²)``. It starts from the linear solution of ``(x_i−cx)² + (y_i−cy)² =
    rho_i²``. The points' z are ignored; the centre is reported at ``R − h0`` above the tip
    plane and the radius is ``R``. Needs ``nominal_radius`` and ``tip_height`` and at least 4
    points; the other knowns (``times`` …) are not used.
    """
    if nominal_radius is None or tip_height is None:
        raise FitRefused(Refusal.MISSING_PRIOR, f"{nominal_radius=}, {tip_height=}")
    if not 0 < tip_height < 2 * nominal_radius:
        raise ValueError(f"tip height {tip_height} m is not between substrate and sphere top")
    xyz = _checked_points(points, amplitudes, n_params=2)
    _check_radius(nominal_radius, min_radius, max_radius)
    solution = _known_radius_solution(
        xyz[:, :2], gaps(amplitudes, curve), nominal_radius, tip_height, noise_floor
    )
    return _accepted(solution, "known_radius", len(xyz), min_radius, max_radius, max_y0_std)


def drifting_priors(config, tip: str, *, piezotube: bool) -> tuple[float, float]:
    """``(height_sigma, creep)`` for ``drifting`` from the rig configuration ``config``
    (``RigConfig``): the tip's height σ (m, ``guide.height_sigma``) and, for a tip moved by
    the open-loop piezotube, the σ per axis (m/s) of its creep velocity, which its command
    frame does not see: ``piezotube_model.creep`` in a direction unknown (``/√3`` per
    axis)."""
    creep = config.piezotube_model.creep / math.sqrt(3.0) if piezotube else 0.0
    return getattr(config.guide.height_sigma, tip), creep


DRIFTING_POINTS = 24
"""At most this many points (the latest) enter a ``drifting`` fit: its walk has three
unknowns a point, so its cost grows with the cube of the points, and an exploration that
goes on after refusals (hundreds of points) would stall the tick; the oldest points, walked
furthest from the centre now, carry the least about it."""


def drifting(
    points: np.ndarray,
    amplitudes: np.ndarray,
    *,
    nominal_radius: float | None = None,
    tip_height: float | None = None,
    curve=None,
    times: np.ndarray | None = None,
    radius_sigma: float = 0.2e-6,
    drift_rate: float = 1e-9,
    creep: float = 0.0,
    height_sigma: float = 5e-9,
    min_radius: float = MIN_RADIUS,
    max_radius: float = MAX_RADIUS,
    max_y0_std: float = MAX_Y0_STD,
    noise_floor: float = NOISE_FLOOR,
    **_known: object,
) -> GuideFit:
    """The amplitude model of `crlb_y0` on a drifting sample (`drift_fit`): the centre at
    the last point's time, fitted jointly with the sample's random walk in x, y, z from the
    points' ``times`` (``drift_rate``, m/√s), the radius (prior ``nominal_radius`` ±
    ``radius_sigma``: the scene's), the tip height (prior ``tip_height`` ±
    ``height_sigma``, m) and, with ``creep`` (m/s per axis) > 0, a constant velocity of the
    tip against its recorded positions (the piezotube's creep); `drifting_priors` gives
    both from the rig's characterisation. Each gap is weighted by the
    ``curve``'s slope at its amplitude over the amplitude noise ``noise_floor``; the curve's
    own error (its regression's covariance, `AmplitudeCurve.gap_factor`, where it has one)
    is a nuisance too, correlated between points of similar amplitude.

    ``y0_std`` is the posterior standard error (the model's, scaled by the whitened
    residuals' rms when above 1). The centre is reported at ``R − h`` above the tip plane,
    with the fitted radius. Without ``times`` (or with any nan) every point counts as taken
    at once: the walk has no time to act and the fit is the static one with a free radius
    and height. Only the latest `DRIFTING_POINTS` points are fitted. Needs
    ``nominal_radius`` and ``tip_height`` and at least 4 points.
    """
    from dualtip.supervisor.estimation.drift_fit import DriftModel, fit_drifting

    if nominal_radius is None or tip_height is None:
        raise FitRefused(Refusal.MISSING_PRIOR, f"{nominal_radius=}, {tip_height=}")
    if not 0 < tip_height < 2 * nominal_radius:
        raise ValueError(f"tip height {tip_height} m is not between substrate and sphere top")
    xyz = _checked_points(points, amplitudes, n_params=2)
    _check_radius(nominal_radius, min_radius, max_radius)
    stamps = np.zeros(len(xyz)) if times is None else np.asarray(times, dtype=float)
    if stamps.shape != (len(xyz),) or not np.isfinite(stamps).all():
        stamps = np.zeros(len(xyz))
    latest = np.argsort(stamps, kind="stable")[-DRIFTING_POINTS:]
    xyz, stamps = xyz[latest], stamps[latest]
    amplitudes = np.asarray(amplitudes, dtype=float)[latest]
    gap = gaps(amplitudes, curve)
    slopes = (np.ones(len(xyz)) if curve is None
              else np.array([curve.slope(a) for a in amplitudes]))
    slopes = np.where(np.isfinite(slopes), slopes, 0.0)
    model = DriftModel(rate=drift_rate, radius_sigma=radius_sigma, height_sigma=height_sigma,
                       sigma=noise_floor, creep=creep)
    start = _horizontal_start(xyz[:, :2], gap, nominal_radius, tip_height)
    curve_factor = None if curve is None else getattr(curve, "gap_factor", lambda _: None)(
        amplitudes)
    fit = fit_drifting(xyz[:, :2], gap, slopes, stamps, t_ref=float(stamps.max()),
                       height_time=float(stamps.min()), radius=nominal_radius,
                       height=tip_height, start=start, model=model, curve_factor=curve_factor)
    if not fit.success:
        raise FitRefused(Refusal.NOT_CONVERGED, fit.message)
    solution = _Solution(
        centre=(*fit.centre, fit.radius - fit.height),
        radius=fit.radius,
        residual_rms=fit.residual_rms,
        y0_std=fit.y0_gain * fit.chi,
        y0_std_floor=fit.y0_gain * max(fit.chi, 1.0),
    )
    return _accepted(solution, "drifting", len(xyz), min_radius, max_radius, max_y0_std)


ESTIMATORS: dict[str, Estimator] = {
    "algebraic": algebraic,
    "drifting": drifting,
    "geometric": geometric,
    "known_radius": known_radius,
}
"""The guide estimators by name, all ``fit(points, amplitudes, **known) -> GuideFit``."""


def gaps(amplitudes: np.ndarray, curve=None) -> np.ndarray:
    """The gaps (m) the ``amplitudes`` (m) mean: through the tip's identified ``curve``
    (anything with ``gap(array) -> array``), or the amplitudes themselves without one."""
    amplitudes = np.asarray(amplitudes, dtype=float)
    return amplitudes if curve is None else np.asarray(curve.gap(amplitudes), dtype=float)


def _half_gaps(xyz: np.ndarray, amplitudes: np.ndarray, curve) -> np.ndarray:
    """The points with Eq. 6's ``z = A/2`` read through the curve: ``z = gap/2``."""
    if curve is None:
        return xyz
    xyz = xyz.copy()
    xyz[:, 2] = 0.5 * gaps(amplitudes, curve)
    return xyz


def crlb_y0(
    points_xy: np.ndarray,
    centre_xy: tuple[float, float],
    radius: float,
    tip_height: float,
    sigma_amplitude: float,
    slope=1.0,
) -> float:
    """Cramér–Rao lower bound (standard deviation, m) on ``y0`` from these tip positions.

    Model: ``A_i = f(g_i) + e_i`` with the gap ``g_i = sqrt((x_i−cx)² + (y_i−cy)² + (R−h0)²)
    − R``, ``e_i`` Gaussian of rms ``sigma_amplitude`` (m), ``slope`` the amplitude curve's
    ``f'(g_i)`` at each point (a scalar or one per point; 1 where the amplitude moves as the
    gap does), unknowns ``(cx, cy)``, ``R = radius`` and ``h0 = tip_height`` known. Fisher
    information ``J = Σ g_i g_iᵀ / σ²`` with ``g_i = ∂A_i/∂(cx, cy)`` at the true centre
    ``centre_xy``; the bound is ``sqrt((J⁻¹)[1, 1])`` (inf if J is singular). Position noise,
    drift and hysteresis are excluded by definition: a ratio of an estimator's rms error to
    this bound above 1 measures what the estimator and the rig add. ``points_xy`` is (k, 2)
    (further columns are ignored).
    """
    gradients = _amplitude_gradients(points_xy, centre_xy, radius, tip_height, slope)
    return sigma_amplitude * _std_gain(gradients[:, :2], index=1)


def crlb_y0_unknown_radius(
    points_xy: np.ndarray,
    centre_xy: tuple[float, float],
    radius: float,
    tip_height: float,
    sigma_amplitude: float,
    slope=1.0,
) -> float:
    """As `crlb_y0`, with the radius unknown too: unknowns ``(cx, cy, R)``, ``h0`` known.

    Never below `crlb_y0` for the same points; the gap is what knowing ``R`` is worth.
    """
    gradients = _amplitude_gradients(points_xy, centre_xy, radius, tip_height, slope)
    return sigma_amplitude * _std_gain(gradients, index=1)


def _amplitude_gradients(
    points_xy: np.ndarray, centre_xy: tuple[float, float], radius: float, tip_height: float,
    slope=1.0,
) -> np.ndarray:
    """``∂A_i/∂(cx, cy, R)`` of the amplitude model of `crlb_y0`, shape (k, 3)."""
    offsets = np.asarray(points_xy, dtype=float)[:, :2] - np.asarray(centre_xy, dtype=float)
    drop = radius - tip_height
    reach = np.sqrt(np.einsum("ij,ij->i", offsets, offsets) + drop * drop)
    gradients = np.column_stack([-offsets / reach[:, None], drop / reach - 1.0])
    return gradients * np.reshape(np.asarray(slope, dtype=float), (-1, 1))


def _checked_points(points: np.ndarray, amplitudes: np.ndarray, n_params: int) -> np.ndarray:
    """The points as a float (k, 3) array, refused if too few for ``n_params`` unknowns
    (at least ``n_params + 1`` so the residual variance exists, and never fewer than 4) or
    collinear/coincident in x–y (then the centre's mirror image through their line fits as
    well, so y0 is undetermined)."""
    xyz = np.asarray(points, dtype=float)
    amps = np.asarray(amplitudes, dtype=float)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or amps.shape != (len(xyz),):
        raise ValueError(f"need points (k, 3) and amplitudes (k,); got {xyz.shape}, {amps.shape}")
    if not (np.isfinite(xyz).all() and np.isfinite(amps).all()):
        raise ValueError("points and amplitudes must be finite")
    needed = max(4, n_params + 1)
    if len(xyz) < needed:
        raise FitRefused(Refusal.TOO_FEW_POINTS, f"{len(xyz)} points, need {needed}")
    axes = np.linalg.svd(xyz[:, :2] - xyz[:, :2].mean(axis=0), compute_uv=False)
    if axes[0] == 0 or axes[1] < _MIN_XY_ASPECT * axes[0]:
        raise FitRefused(Refusal.Y0_ILL_DETERMINED, "points collinear or coincident in x-y")
    return xyz


def _std_gain(jacobian: np.ndarray, index: int) -> float:
    """``sqrt(((JᵀJ)⁻¹)[index, index])``: the standard error of parameter ``index`` per unit
    residual rms, from the SVD of the column-equilibrated Jacobian (no normal equations).

    Directions of J's null space that do not involve the parameter are ignored (a free,
    undetermined z does not make y0 undetermined); inf if the parameter involves one.
    """
    rows, cols = jacobian.shape
    norms = np.linalg.norm(jacobian, axis=0)
    if rows < cols or norms[index] == 0:
        return math.inf
    _, singular, vt = np.linalg.svd(jacobian / np.where(norms > 0, norms, 1.0))
    null = singular <= _NULL_RTOL * singular[0]
    if np.any(np.abs(vt[null, index]) > _NULL_COMPONENT):
        return math.inf
    weights = vt[~null, index] / singular[~null]
    return math.sqrt(weights @ weights) / norms[index]


def _residual_std(residuals: np.ndarray, n_params: int) -> float:
    """Unbiased residual rms ``sqrt(Σ r² / (k − p))``, in the residuals' units."""
    return math.sqrt(residuals @ residuals / (len(residuals) - n_params))


def _normalised(xyz: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """``(mean, scale, (xyz − mean)/scale)`` with ``scale`` the rms distance to the mean (m)."""
    mean = xyz.mean(axis=0)
    centred = xyz - mean
    scale = math.sqrt(np.einsum("ij,ij->", centred, centred) / len(xyz))
    return mean, scale, centred / scale


def _algebraic_solution(xyz: np.ndarray, noise_floor: float) -> _Solution:
    """Eq. 7 solved by `lstsq` in normalised coordinates ``u``: ``|u|² = a·u + e`` gives
    centre ``a/2`` and radius² ``|a/2|² + e``."""
    mean, scale, unit = _normalised(xyz)
    design = np.column_stack([unit, np.ones(len(unit))])
    target = np.einsum("ij,ij->i", unit, unit)
    coeffs, *_ = np.linalg.lstsq(design, target, rcond=None)
    centre_unit = coeffs[:3] / 2
    radius_sq = centre_unit @ centre_unit + coeffs[3]
    if radius_sq <= 0:
        raise FitRefused(Refusal.RADIUS_IMPLAUSIBLE, "algebraic fit gave no real sphere")
    radius_unit = math.sqrt(radius_sq)
    distances = np.linalg.norm(unit - centre_unit, axis=1) - radius_unit
    residual_std = _residual_std(target - design @ coeffs, n_params=4)
    # An algebraic residual is about 2 r times the distance residual.
    floor_std = 2 * radius_unit * noise_floor / scale
    y0_gain = scale * _std_gain(design, index=1) / 2
    return _Solution(
        centre=tuple(mean + scale * centre_unit),
        radius=scale * radius_unit,
        residual_rms=scale * math.sqrt(np.mean(distances**2)),
        y0_std=y0_gain * residual_std,
        y0_std_floor=y0_gain * max(residual_std, floor_std),
    )


def _geometric_solution(xyz: np.ndarray, start: _Solution, noise_floor: float) -> _Solution:
    """Orthogonal-distance refinement of ``start`` over ``(cx, cy, cz, r)``, in normalised
    coordinates (Levenberg–Marquardt)."""
    mean, scale, unit = _normalised(xyz)
    initial = np.append((np.asarray(start.centre) - mean) / scale, start.radius / scale)

    def residuals(params: np.ndarray) -> np.ndarray:
        return np.linalg.norm(unit - params[:3], axis=1) - params[3]

    def jacobian(params: np.ndarray) -> np.ndarray:
        offsets = unit - params[:3]
        distances = np.linalg.norm(offsets, axis=1)
        return np.column_stack([-offsets / distances[:, None], -np.ones(len(unit))])

    from scipy.optimize import least_squares

    fit = least_squares(residuals, initial, jac=jacobian, method="lm")
    if not fit.success:
        raise FitRefused(Refusal.NOT_CONVERGED, fit.message)
    return _nonlinear_solution(
        centre_unit=fit.x[:3],
        radius=scale * fit.x[3],
        mean=mean,
        scale=scale,
        fit=fit,
        noise_floor=noise_floor,
    )


def _horizontal_start(xy: np.ndarray, gap: np.ndarray, radius: float,
                      tip_height: float) -> tuple[float, float]:
    """The centre (m) solving ``(x_i−cx)² + (y_i−cy)² = rho_i²`` linearly, ``rho_i`` the
    horizontal distance the gap ``g_i`` means for a sphere of ``radius`` and a tip at
    ``tip_height``: a start for the nonlinear fits."""
    mean, scale, unit = _normalised(xy)
    rho_sq = ((radius + gap) ** 2 - (radius - tip_height) ** 2) / scale**2
    design = np.column_stack([2 * unit, -np.ones(len(unit))])
    target = np.einsum("ij,ij->i", unit, unit) - rho_sq
    centre = np.linalg.lstsq(design, target, rcond=None)[0][:2]
    return tuple(float(v) for v in mean + scale * centre)


def _known_radius_solution(
    xy: np.ndarray, amplitudes: np.ndarray, radius: float, tip_height: float, noise_floor: float
) -> _Solution:
    """The amplitude-residual fit of `known_radius` over ``(cx, cy)``, in normalised
    coordinates, started from the linear solution of the horizontal-distance equations."""
    mean, scale, unit = _normalised(xy)
    drop = (radius - tip_height) / scale
    reach = (radius + amplitudes) / scale
    rho_sq = reach**2 - drop**2
    # (x−cx)² + (y−cy)² = rho² is linear in (cx, cy, cx² + cy²).
    design = np.column_stack([2 * unit, -np.ones(len(unit))])
    target = np.einsum("ij,ij->i", unit, unit) - rho_sq
    initial = np.linalg.lstsq(design, target, rcond=None)[0][:2]

    def residuals(centre: np.ndarray) -> np.ndarray:
        offsets = unit - centre
        return np.sqrt(np.einsum("ij,ij->i", offsets, offsets) + drop**2) - reach

    def jacobian(centre: np.ndarray) -> np.ndarray:
        offsets = unit - centre
        return -offsets / (residuals(centre) + reach)[:, None]

    from scipy.optimize import least_squares

    fit = least_squares(residuals, initial, jac=jacobian, method="lm")
    if not fit.success:
        raise FitRefused(Refusal.NOT_CONVERGED, fit.message)
    return _nonlinear_solution(
        centre_unit=np.append(fit.x, drop),
        radius=radius,
        mean=np.append(mean, 0.0),
        scale=scale,
        fit=fit,
        noise_floor=noise_floor,
    )


def _nonlinear_solution(
    *,
    centre_unit: np.ndarray,
    radius: float,
    mean: np.ndarray,
    scale: float,
    fit: "OptimizeResult",
    noise_floor: float,
) -> _Solution:
    """A `_Solution` from a `least_squares` result whose residuals and parameters are lengths
    divided by ``scale``; ``y0``'s index in the parameters is 1."""
    residual_std = _residual_std(fit.fun, n_params=len(fit.x))
    y0_gain = scale * _std_gain(fit.jac, index=1)
    return _Solution(
        centre=tuple(mean + scale * centre_unit),
        radius=radius,
        residual_rms=scale * math.sqrt(np.mean(fit.fun**2)),
        y0_std=y0_gain * residual_std,
        y0_std_floor=y0_gain * max(residual_std, noise_floor / scale),
    )


def _check_radius(radius: float, min_radius: float, max_radius: float) -> None:
    if not min_radius <= radius <= max_radius:
        raise FitRefused(
            Refusal.RADIUS_IMPLAUSIBLE, f"{radius:.3e} m outside [{min_radius}, {max_radius}] m"
        )


def _accepted(
    solution: _Solution,
    estimator: str,
    n_points: int,
    min_radius: float,
    max_radius: float,
    max_y0_std: float,
) -> GuideFit:
    """The `GuideFit` of ``solution``, refused if y0's standard error (with the residual rms
    floored at the noise floor) exceeds ``max_y0_std`` or the radius is implausible. y0 is
    judged first: an ill-determined fit has an arbitrary radius too."""
    if not solution.y0_std_floor <= max_y0_std:
        raise FitRefused(
            Refusal.Y0_ILL_DETERMINED,
            f"y0 standard error {solution.y0_std_floor:.3e} m above {max_y0_std:.3e} m",
        )
    _check_radius(solution.radius, min_radius, max_radius)
    return GuideFit(
        centre=tuple(float(c) for c in solution.centre),
        radius=float(solution.radius),
        y0=float(solution.centre[1]),
        residual_rms=float(solution.residual_rms),
        y0_std=float(solution.y0_std),
        estimator=estimator,
        n_points=n_points,
    )
