"""A sphere's radius from an alignment's contact points, against a prior (the scene estimate's).

The guide (``sphere_fit``) wants only the grasp line; the scene estimate also wants the radius,
which the map gives to ±0.2 µm and which sets how far the centre lies beyond a tip in
contact. The contact points constrain it: each point's amplitude is its gap to the surface, so
it lies ``√((R + A)² − (R − h)²)`` from the centre's vertical axis (``h`` the tip height
above the substrate), and points spread across the facing hemisphere fix the curvature of
those contours, hence ``R``. This fits ``(cx, cy, R)`` by least squares on the amplitude
residuals plus the prior ``R0 ± σ0`` as one more residual (a maximum a posteriori estimate
under Gaussian noise). Lengths in m, in the points' frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dualtip.supervisor.estimation.sphere_fit import NOISE_FLOOR

__all__ = ["MODEL_SIGMA", "SphereSize", "sphere_size"]

MODEL_SIGMA = 20e-9
"""m: σ added to the fitted radius for what the amplitude model leaves out (taps nudging the
sphere during the exploration, the tip's shape, the open-loop tube's error for Tip II)."""


@dataclass(frozen=True, slots=True)
class SphereSize:
    """The fitted centre (m, the points' frame) and radius with their σ (m)."""

    centre: tuple[float, float]
    radius: float
    centre_sigma: tuple[float, float]
    radius_sigma: float


def sphere_size(points: np.ndarray, amplitudes: np.ndarray, tip_height: float,
                prior: float, prior_sigma: float) -> SphereSize:
    """Fit ``(cx, cy, R)`` to the contact points ``(x, y, ·)`` and their amplitudes (m) at
    tip height ``tip_height`` (m), with the prior radius ``prior ± prior_sigma`` (m).

    The amplitude noise is taken as the residual rms, at least ``NOISE_FLOOR``; the radius's
    σ adds ``MODEL_SIGMA`` in quadrature. Needs at least 3 points.
    """
    from scipy.optimize import least_squares  # lazily: validate and --help load no scipy

    xy = np.asarray(points, dtype=float)[:, :2]
    gaps = np.asarray(amplitudes, dtype=float)
    if len(xy) < 3:
        raise ValueError(f"need at least 3 contact points, got {len(xy)}")
    mean = xy.mean(axis=0)
    scale = prior
    unit, h = (xy - mean) / scale, tip_height / scale
    reach0 = (prior + gaps) / scale
    rho_sq = reach0 ** 2 - (1.0 - h) ** 2
    design = np.column_stack([2.0 * unit, -np.ones(len(unit))])
    start = np.linalg.lstsq(design, np.einsum("ij,ij->i", unit, unit) - rho_sq, rcond=None)[0]

    def amplitude_residuals(params: np.ndarray) -> np.ndarray:
        cx, cy, r = params
        horizontal_sq = (unit[:, 0] - cx) ** 2 + (unit[:, 1] - cy) ** 2
        return np.sqrt(horizontal_sq + (r - h) ** 2) - r - gaps / scale

    def solve(noise: float):
        weight = scale / noise

        def residuals(params: np.ndarray) -> np.ndarray:
            return np.append(weight * amplitude_residuals(params),
                             (params[2] * scale - prior) / prior_sigma)

        return least_squares(residuals, (start[0], start[1], 1.0), method="lm")

    fit = solve(NOISE_FLOOR)
    rms = math.sqrt(float(np.mean(amplitude_residuals(fit.x) ** 2))) * scale
    if rms > NOISE_FLOOR:
        fit = solve(rms)
    covariance = np.linalg.pinv(fit.jac.T @ fit.jac) * scale * scale
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    cx, cy, r = fit.x
    return SphereSize(
        centre=(float(mean[0] + cx * scale), float(mean[1] + cy * scale)),
        radius=float(r * scale),
        centre_sigma=(float(sigma[0]), float(sigma[1])),
        radius_sigma=float(math.hypot(sigma[2], MODEL_SIGMA)),
    )
