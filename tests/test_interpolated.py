"""``amplitude.interpolated``: a curve's scalar look-up in Python gives ``np.interp``'s float
to the bit (the summaries and the sim's fingerprints depend on it)."""

import math

import numpy as np
from dualtip.supervisor.estimation.amplitude import AmplitudeCurve, interpolated


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) ==
                                                 math.copysign(1, b))


def test_random_tables_and_points_match_np_interp_bit_for_bit():
    rng = np.random.default_rng(17)
    for _ in range(300):
        n = int(rng.integers(2, 300))
        xp = np.cumsum(rng.uniform(1e-12, 1e-9, n)) + rng.uniform(-1e-7, 1e-7)
        fp = np.cumsum(rng.uniform(0.0, 3e-9, n)) * rng.choice((1.0, -1.0))
        if n > 3:
            fp[1] = fp[2]  # a flat stretch
        xs = np.concatenate([rng.uniform(xp[0] - 1e-9, xp[-1] + 1e-9, 200), xp,
                             (xp[:-1] + xp[1:]) / 2, np.nextafter(xp, np.inf),
                             np.nextafter(xp, -np.inf), [np.nan, -np.inf, np.inf]])
        for x in xs.tolist():
            assert _same(interpolated(x, xp, fp), float(np.interp(x, xp, fp))), (x, n)


def test_a_curve_reads_floats_as_np_interp_and_arrays_unchanged():
    amplitudes = np.linspace(5e-9, 40e-9, 257)
    gaps = np.maximum.accumulate(np.sin(amplitudes * 1e8) * 1e-8 + amplitudes)
    curve = AmplitudeCurve(amplitudes, gaps)
    rising_gaps, rising_amplitudes = curve._rising
    for a in np.random.default_rng(3).uniform(0.0, 50e-9, 2000).tolist():
        assert curve.gap(a) == float(np.interp(a, amplitudes, gaps))
        g = a - 10e-9
        assert curve.amplitude(g) == float(np.interp(g, rising_gaps, rising_amplitudes))
    assert type(curve.gap(20e-9)) is float
    array = curve.gap(np.array([10e-9, 20e-9]))
    assert isinstance(array, np.ndarray) and array.shape == (2,)


def test_nan_gives_nan():
    assert math.isnan(interpolated(math.nan, np.array([0.0, 1.0]), np.array([0.0, 1.0])))


def test_a_one_point_table_gives_its_value_for_any_x_as_np_interp_does():
    """A curve whose gaps are flat has a one-point rising table; np.interp's one-point branch
    has no nan check."""
    xp, fp = np.array([1e-9]), np.array([5e-9])
    for x in (math.nan, -math.inf, 0.0, 1e-9, 2e-9, math.inf):
        assert _same(interpolated(x, xp, fp), float(np.interp(x, xp, fp))), x
    curve = AmplitudeCurve(np.linspace(1e-9, 2e-9, 5), np.full(5, 3e-9))
    assert curve.amplitude(math.nan) == float(np.interp(math.nan, *curve._rising)) == 1e-9
