"""The tapping amplitude against the tip–surface gap, identified from a tip's approach.

The supervisor does not assume the amplitude *is* the gap: while a tip is lowered onto the
bare substrate (``lower`` automations) `Approach` records, every tick, the driven height
``z`` (the motorized stage's readback for Tip I; the intended, compensated piezotube
position for Tip II), the amplitude ``A`` and the static force ``F``. The descent goes on
until the tip presses the substrate (``alignment.touch_force``). Then `fit_approach`:

1. **Touch.** Pressed, the force rises linearly with the press: the contact samples
   (``F − F_free ≥ CONTACT_FROM``) are fitted by ``z = z_touch − F/k`` (``z`` regressed on
   ``F``, the quieter of the two), and ``z_touch`` (m) is where that line meets the free
   force (`touch_height`: ``k`` fitted, held near the calibrated stiffness when the
   heights are noisy). It needs no amplitude model. With fewer than `MIN_CONTACT` contact
   samples the first contact sample's ``z`` is taken.
2. **Curve.** With ``gap = z − z_touch`` the gap is regressed on the amplitude (the
   amplitude's noise, 2 nm, is below the motorized readback's): a cubic B-spline in ``A``
   whose coefficients are constrained non-decreasing (`scipy.optimize.lsq_linear`), so the
   curve is smooth and monotone, with no physical form assumed; a light penalty on the
   coefficients' curvature steadies the ends (`SMOOTHING`). Only amplitudes up to
   ``high`` (a fraction of ``A0``) are fitted: nearer ``A0`` the amplitude hardly changes
   with the gap and the gap is not determined by it.

`AmplitudeCurve` keeps the fit as a dense monotone table; `gap` and `amplitude` convert
either way by linear interpolation in it, and hold the end value outside the fitted
amplitudes (below them the tip presses harder than the approach did; above them it is
nearly free). Its error is the regression's: about the readback noise over the square root
of the samples per spline interval (Tip I, 12.5 nm rms per sample: ≈ 3 nm; Tip II, whose
position is the intended command: below 1 nm, plus the tube model's gain error, which
scales the gaps, until the piezotube is identified).
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

__all__ = ["CONTACT_FROM", "MIN_CONTACT", "AmplitudeCurve", "Approach", "fit_approach",
           "interpolated", "touch_height"]

CONTACT_FROM = 20e-9
"""N above the free force from which a sample counts as pressing (20 × the force noise)."""
MIN_CONTACT = 4
"""Contact samples needed to fit the force line at touch."""
STIFFNESS_PRIOR = 0.05
"""Relative uncertainty of the calibrated cantilever stiffness, as a prior on the force
line's slope at touch."""
INTERVALS = 8
"""Spline intervals over the fitted amplitudes (≈ 40 nm each for a 0.4 µm A0)."""
TABLE = 257
"""Points of the table a curve is kept as."""
SMOOTHING = 1.0
"""Weight of the spline coefficients' second differences against the samples' residuals
(both in m): it holds the ends of the fitted range, where few samples lie, to the trend
inside it (a P-spline), and is negligible against a few hundred samples' misfit."""


class AmplitudeCurve:
    """A monotone amplitude-vs-gap curve of one tip (m both ways).

    ``amplitudes`` (increasing) and ``gaps`` (non-decreasing) are the table; ``gap <
    0`` means pressed. `touch_amplitude` is the amplitude at gap 0 (m). A fitted curve
    also keeps its spline's ``knots`` and a factor ``F`` of its coefficients' covariance
    (``coefficient_factor``, m: the regression's, ``Σ = F Fᵀ``), from which `gap_factor`
    gives the covariance of its gap errors at any amplitudes; a tabled curve has none.
    """

    __slots__ = ("_rising", "amplitudes", "coefficient_factor", "gaps", "knots", "samples")

    def __init__(self, amplitudes: np.ndarray, gaps: np.ndarray, samples: int = 0,
                 knots: np.ndarray | None = None, coefficient_factor: np.ndarray | None = None):
        amplitudes, gaps = np.asarray(amplitudes, float), np.asarray(gaps, float)
        if amplitudes.ndim != 1 or amplitudes.shape != gaps.shape or len(amplitudes) < 2:
            raise ValueError("need two equal 1-D tables of at least 2 points")
        if np.any(np.diff(amplitudes) <= 0) or np.any(np.diff(gaps) < 0):
            raise ValueError("amplitudes must increase and gaps must not decrease")
        self.amplitudes, self.gaps, self.samples = amplitudes, gaps, samples
        self.knots, self.coefficient_factor = knots, coefficient_factor
        self._rising = _rising(gaps, amplitudes)
        """The table where the gap rises (`amplitude`'s inverse), built with the curve:
        off the tick for a fitted one (a calibration's entry read it: ≈ 0.1 ms a call)."""

    @classmethod
    def fit(cls, gaps, amplitudes, *, high: float, intervals: int = INTERVALS) -> AmplitudeCurve:
        """Least-squares monotone spline ``gap(A)`` through samples with ``A ≤ high`` (m)."""
        from scipy.interpolate import BSpline  # here, not at import: start-up stays fast
        from scipy.optimize import lsq_linear

        gaps, amplitudes = np.asarray(gaps, float), np.asarray(amplitudes, float)
        kept = amplitudes <= high
        gaps, amplitudes = gaps[kept], amplitudes[kept]
        if len(gaps) < 2 * (intervals + 3):
            raise ValueError(f"{len(gaps)} samples below {high:.3g} m, need "
                             f"{2 * (intervals + 3)}")
        low, top = (float(v) for v in np.percentile(amplitudes, [1.0, 100.0]))
        knots = np.concatenate([[low] * 3, np.linspace(low, top, intervals + 1), [top] * 3])
        basis = BSpline.design_matrix(np.clip(amplitudes, low, top), knots, 3).toarray()
        # Coefficients c = L·d (L lower-triangular ones): c non-decreasing ⇔ d[1:] ≥ 0.
        n = basis.shape[1]
        cumulative = np.tril(np.ones((n, n)))
        penalty = SMOOTHING * np.diff(np.eye(n), 2, axis=0) @ cumulative
        design = np.vstack([basis @ cumulative, penalty])
        target = np.concatenate([gaps, np.zeros(len(penalty))])
        steps = np.linalg.lstsq(design, target, rcond=None)[0]
        if np.any(steps[1:] < 0.0):  # the bounded solve only when the free one is not monotone
            lower = np.zeros(n)
            lower[0] = -np.inf
            steps = lsq_linear(design, target, bounds=(lower, np.inf)).x
        spline = BSpline(knots, cumulative @ steps, 3)
        table = np.linspace(low, top, TABLE)
        residual = gaps - basis @ cumulative @ steps
        variance = float(residual @ residual) / max(len(gaps) - n, 1)
        _, singular, vt = np.linalg.svd(design, full_matrices=False)
        factor = cumulative @ (vt.T / singular) * math.sqrt(variance)
        return cls(table, np.maximum.accumulate(spline(table)), samples=len(gaps),
                   knots=knots, coefficient_factor=factor)

    def gap_factor(self, amplitudes) -> np.ndarray | None:
        """A factor ``G`` (k, m; m) of the covariance ``G Gᵀ`` of the curve's gap errors at
        ``amplitudes`` (m, k of them), from the regression (the samples' residual variance
        over the spline's design, the monotone constraint ignored); None for a curve that
        was not fitted."""
        if self.coefficient_factor is None:
            return None
        from scipy.interpolate import BSpline

        knots = self.knots
        inside = np.clip(np.asarray(amplitudes, float), knots[0], knots[-1])
        return BSpline.design_matrix(inside, knots, 3).toarray() @ self.coefficient_factor

    def gap(self, amplitude):
        """Gap (m) at ``amplitude`` (m); a float for a float, an array for an array."""
        if type(amplitude) is float:
            return interpolated(amplitude, self.amplitudes, self.gaps)
        result = np.interp(amplitude, self.amplitudes, self.gaps)
        return float(result) if np.ndim(result) == 0 else result

    def amplitude(self, gap):
        """Amplitude (m) at ``gap`` (m): the smallest table amplitude reaching it."""
        gaps, amplitudes = self._rising
        if type(gap) is float:
            return interpolated(gap, gaps, amplitudes)
        result = np.interp(gap, gaps, amplitudes)
        return float(result) if np.ndim(result) == 0 else result

    def slope(self, amplitude: float) -> float:
        """``dA/dgap`` at ``amplitude`` (dimensionless), from the table's neighbours."""
        k = min(max(int(np.searchsorted(self.amplitudes, amplitude)), 1), len(self.gaps) - 1)
        dg = self.gaps[k] - self.gaps[k - 1]
        return math.inf if dg <= 0 else float((self.amplitudes[k] - self.amplitudes[k - 1]) / dg)

    @property
    def touch_amplitude(self) -> float:
        """Amplitude at touch (gap 0), m."""
        return self.amplitude(0.0)

    def scaled(self, factor: float) -> AmplitudeCurve:
        """The curve with its gaps multiplied by ``factor`` (a corrected length scale).

        Called on the tick that applies a calibration: for ``factor > 0`` the tables are
        valid by construction (the amplitudes unchanged, the gaps still non-decreasing), so
        they are not checked again (≈ 0.1 ms of that tick); any other factor is checked
        (and refused) as a new curve is."""
        covariance = None if self.coefficient_factor is None else self.coefficient_factor * factor
        if not factor > 0.0:
            return AmplitudeCurve(self.amplitudes, self.gaps * factor, self.samples,
                                  self.knots, covariance)
        curve = object.__new__(AmplitudeCurve)
        gaps = self.gaps * factor
        curve.amplitudes, curve.gaps, curve.samples = self.amplitudes, gaps, self.samples
        curve.knots, curve.coefficient_factor = self.knots, covariance
        curve._rising = _rising(gaps, self.amplitudes)
        return curve

    def summary(self) -> dict:
        """What a run summary keeps of the curve: fitted range, touch amplitude, samples."""
        return {"amplitude_range_m": [float(self.amplitudes[0]), float(self.amplitudes[-1])],
                "gap_range_m": [float(self.gaps[0]), float(self.gaps[-1])],
                "touch_amplitude_m": self.touch_amplitude, "samples": self.samples}

    def __repr__(self) -> str:
        return (f"AmplitudeCurve(A {self.amplitudes[0]:.3g}–{self.amplitudes[-1]:.3g} m, "
                f"gap {self.gaps[0]:.3g}–{self.gaps[-1]:.3g} m, {self.samples} samples)")


def interpolated(x: float, xp: np.ndarray, fp: np.ndarray) -> float:
    """``float(np.interp(x, xp, fp))`` for a float ``x`` and a strictly increasing ``xp`` (a
    curve's tables), to the bit: NumPy's own steps (``arr_interp`` in ``compiled_base.c``: a
    one-point table's value for any ``x``, nan too; the last ``j`` with ``xp[j] ≤ x``, the
    ends and an exact knot taken
    as they are, else ``slope·(x − xp[j]) + fp[j]`` with ``slope = (fp[j+1] − fp[j]) /
    (xp[j+1] − xp[j])``, the other end's form if that is nan) in double precision, in the same
    order. Without ``np.interp``'s conversions of its arguments to arrays: ≈ 5 µs a call
    warm and tens on a cold tick (a contact's gap, a calibration's level)."""
    last = len(xp) - 1
    if last == 0:
        return float(fp[0])
    if x != x:
        return x
    if x > xp[last]:
        return float(fp[last])
    if x < xp[0]:
        return float(fp[0])
    j = bisect_right(xp, x) - 1
    if j == last:
        return float(fp[j])
    x0 = float(xp[j])
    if x0 == x:
        return float(fp[j])
    x1, y0, y1 = float(xp[j + 1]), float(fp[j]), float(fp[j + 1])
    slope = (y1 - y0) / (x1 - x0)
    result = slope * (x - x0) + y0
    if result != result:
        result = slope * (x - x1) + y1
        if result != result and y0 == y1:
            result = y0
    return result


def _rising(gaps: np.ndarray, amplitudes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(gaps, amplitudes)`` (m) where the gap rises: the first point and each one whose gap
    exceeds the one before (the table `AmplitudeCurve.amplitude` interpolates)."""
    rising = np.concatenate([[True], np.diff(gaps) > 0])
    return gaps[rising], amplitudes[rising]


class Approach:
    """Samples ``(z, A, F)`` (m, m, N) of one descent, in preallocated blocks of ``block``
    rows.

    `add` is called every tick of the descent: three float stores into the current block;
    a full block is never copied or grown — the next sample starts a new one (an
    allocation of ``block`` rows, 24 KiB by default, once every ``block`` ticks). Growing
    one array by doubling copied all the samples so far on the tick it doubled (a
    9 000-sample descent: 0.2–0.4 ms, three times, at 4 kHz more than a period). The
    blocks are joined only when the samples are read (`samples`, off the tick: the fit);
    pickled (sent to the offload's helper) they go as the blocks, views of their own memory.
    """

    __slots__ = ("_block", "_blocks", "_count", "_row", "free_force")

    BLOCK = 1024
    """Rows of a block (≈ 0.25 s of descent at 4 kHz)."""

    def __init__(self, free_force: float = 0.0, block: int = BLOCK):
        self.free_force = free_force
        self._block = np.empty((block, 3))
        self._blocks = [self._block]
        self._row = 0
        self._count = 0

    def add(self, z: float, amplitude: float, force: float) -> None:
        block, row = self._block, self._row
        if row == len(block):
            block = self._block = np.empty_like(block)
            self._blocks.append(block)
            row = 0
        store = block[row]
        store[0], store[1], store[2] = z, amplitude, force
        self._row = row + 1
        self._count += 1

    def __len__(self) -> int:
        return self._count

    @property
    def capacity(self) -> int:
        """Samples the allocated blocks hold."""
        return len(self._blocks) * len(self._block)

    def _filled(self) -> list[np.ndarray]:
        """The blocks, the last one cut to its samples (views)."""
        return [*self._blocks[:-1], self._block[: self._row]]

    def __reduce__(self):
        """Pickled with its samples only, block by block (no join, no spare capacity: the
        offload's helper joins them, ≈ 0.22 MB for a 9 000-sample descent)."""
        return _restored, (self.free_force, self._filled())

    @property
    def samples(self) -> np.ndarray:
        """The samples so far, shape (k, 3): z, A, F (a view while they fit one block, else
        a joined copy)."""
        if len(self._blocks) == 1:
            return self._block[: self._row]
        return np.concatenate(self._filled())


def _restored(free_force: float, blocks: list[np.ndarray]) -> Approach:
    """An `Approach` holding ``blocks`` (each (k, 3)) joined, as pickled."""
    samples = np.concatenate(blocks) if len(blocks) > 1 else np.array(blocks[0])
    approach = Approach(free_force, block=max(len(samples), 1))
    approach._block[: len(samples)] = samples
    approach._row = approach._count = len(samples)
    return approach


def touch_height(z: np.ndarray, force: np.ndarray, free_force: float,
                 stiffness: float) -> float:
    """The driven height (m) at which the tip touches: the contact samples' line
    ``z = z_touch − (F − F_free)/k`` at ``F = F_free`` (see the module docstring).

    The line's slope ``1/k`` is fitted, pulled towards the calibrated ``1/stiffness``
    (N/m) with a prior of ``STIFFNESS_PRIOR`` relative spread, weighed against the data's
    own information (their residual variance): a readback as noisy as the motorized
    stage's dwells on few plateaus while pressing, and a free slope through them would
    throw the extrapolated touch by several nm; a quiet one (the piezotube's command)
    fits its own slope.
    """
    pressing = force - free_force >= CONTACT_FROM
    if not pressing.any():
        raise ValueError("the approach never pressed the substrate")
    if pressing.sum() < MIN_CONTACT:
        return float(z[np.argmax(pressing)])
    press, height = force[pressing] - free_force, z[pressing]
    mean_f, mean_z = float(press.mean()), float(height.mean())
    spread = float(((press - mean_f) ** 2).sum())
    slope = float(((press - mean_f) * (height - mean_z)).sum()) / spread
    residual = height - mean_z - slope * (press - mean_f)
    variance = max(float(residual @ residual) / max(len(press) - 2, 1), 1e-30)
    prior = -1.0 / stiffness
    data_weight, prior_weight = spread / variance, 1.0 / (STIFFNESS_PRIOR * prior) ** 2
    slope = (slope * data_weight + prior * prior_weight) / (data_weight + prior_weight)
    return mean_z - slope * mean_f


def fit_approach(approach: Approach, *, high: float,
                 stiffness: float) -> tuple[float, AmplitudeCurve]:
    """``(z_touch, curve)`` of an approach (module docstring); ``high`` in m, the
    cantilever's calibrated ``stiffness`` in N/m."""
    z, amplitude, force = approach.samples.T
    z_touch = touch_height(z, force, approach.free_force, stiffness)
    return z_touch, AmplitudeCurve.fit(z - z_touch, amplitude, high=high)
