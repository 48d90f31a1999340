"""Identifying the piezotube's model from a sweep measured against a reference.

The model is the compensation's (``dualtip.supervisor.estimation.hysteresis``): one play
operator of half-width ``r`` and weight ``w``, times a gain::

    p ← clamp(p, c − r, c + r)
    y = gain·((1 − w)·c + w·p) + offset + drift·t

with ``c`` the command sent (m), ``y`` the tube's measured position (m, up to the
``offset``) and ``drift`` the tube's creep along the axis plus the sample's (m/s). For a
given ``r`` the play states follow exactly from the commands, and ``y`` is linear in
``a = gain·(1 − w)``, ``b = gain·w``, ``offset`` and ``drift``: one linear least-squares
solve per candidate ``r``. `PlayFitter` scans ``r`` on a grid and refines the best cell by a
parabola through its neighbours; the result is the candidate of least misfit. It evaluates a
few candidates per call, so that a 1 kHz loop can run it between ticks' other work.

The data must start at a reversal that follows a leg long enough to saturate the play (at
least one span): the play's state at the reversal command ``c_turn`` is ``c_turn − r`` after
a rising leg (``c_turn + r`` after a falling one), whatever it was before. Within the data
each monotone run of commands gives the states in closed form (a rising run:
``p = max(p_start, cummax(c − r))``).

What limits the result: the reference's accuracy (the closed-loop nanostage), the position
noise over the number of samples in the play's reversals (a few nm over hundreds of samples:
``w`` to ≈ 1e-3, the gain to ≈ 1e-4), the sample's random drift (≈ 1 nm over the sweep),
and spans beyond ``max_span`` (refused: the sweep does not reach saturation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PlayFit", "PlayFitter", "play_states"]

GRID = 10e-9
"""m: spacing of the half-width grid."""


CANDIDATES = 4
"""Half-widths `PlayFitter.advance` evaluates a call by default: on the tick, a tick's worth
of the fit (the calibration's fit stage lasts as many ticks, `calibrate.fit_play`)."""

@dataclass(frozen=True, slots=True)
class PlayFit:
    """An identified tube model (see the module docstring): ``width`` (w), ``span`` (2r, m),
    ``gain``, ``offset`` (m), ``drift`` (m/s), the rms misfit (m), the play's state after the
    last sample (m, command units) and the number of samples."""

    width: float
    span: float
    gain: float
    offset: float
    drift: float
    residual_rms: float
    play_end: float
    samples: int
    noise_rms: float = math.nan
    """m: the residuals' white part, ``std(diff(residual))/√2``: a model that fits leaves
    only that (``residual_rms ≈ noise_rms``); a larger ``residual_rms`` is misfit."""


def _runs(commands: np.ndarray) -> list[tuple[int, int, float]]:
    """Monotone runs ``(start, stop, direction)`` of ``commands`` (ties join either)."""
    steps = np.sign(np.diff(commands))
    runs, start, direction = [], 0, 0.0
    for k, step in enumerate(steps, start=1):
        if step == 0.0:
            continue
        if direction == 0.0:
            direction = step
        elif step != direction:
            runs.append((start, k, direction))
            start, direction = k, step
    runs.append((start, len(commands), direction or 1.0))
    return runs


def play_states(commands: np.ndarray, half: float, turn: float, rising_before: bool,
                runs: list[tuple[int, int, float]] | None = None) -> np.ndarray:
    """The play operator's states (m) over ``commands`` (m) for half-width ``half`` (m),
    starting saturated by a rising (or falling) leg that ended at the command ``turn`` (m)."""
    commands = np.asarray(commands, dtype=float)
    runs = _runs(commands) if runs is None else runs
    states = np.empty_like(commands)
    state = turn - half if rising_before else turn + half
    for start, stop, direction in runs:
        run = commands[start:stop]
        if direction > 0:
            states[start:stop] = np.maximum(state, np.maximum.accumulate(run - half))
        else:
            states[start:stop] = np.minimum(state, np.minimum.accumulate(run + half))
        state = states[stop - 1]
    return states


class PlayFitter:
    """Least squares of the tube model over the half-width, a few candidates per `advance`.

    ``commands``, ``positions`` (m) and ``times`` (s) are the samples; the saturating leg
    before them ended at the command ``turn`` (m), going up if ``rising_before``; half-widths
    up to ``max_span/2`` are tried. `result` is the `PlayFit` once `advance` has returned
    True.
    """

    def __init__(self, commands, positions, times, *, turn: float, rising_before: bool,
                 max_span: float):
        self.commands = np.asarray(commands, dtype=float)
        self.positions = np.asarray(positions, dtype=float)
        times = np.asarray(times, dtype=float)
        if len(self.commands) < 8 or self.commands.shape != self.positions.shape:
            raise ValueError("need at least 8 matching commands and positions")
        self.turn, self.rising_before = turn, rising_before
        self._times = times - times[0]
        self._runs = _runs(self.commands)
        self._pending = list(np.arange(GRID, max_span / 2.0 + 0.5 * GRID, GRID))
        self._tried: dict[float, float] = {}
        self._refined = False
        self.result: PlayFit | None = None

    def _solve(self, half: float):
        states = play_states(self.commands, half, self.turn, self.rising_before, self._runs)
        design = np.column_stack([self.commands, states, np.ones_like(states), self._times])
        coeffs, *_ = np.linalg.lstsq(design, self.positions, rcond=None)
        residual = self.positions - design @ coeffs
        return float(residual @ residual), coeffs, states, residual

    def advance(self, evaluations: int = CANDIDATES) -> bool:
        """Evaluate up to ``evaluations`` candidates; True once the fit is done."""
        if self.result is not None:
            return True
        for _ in range(evaluations):
            if not self._pending:
                if self._refined:
                    self._finish()
                    return True
                self._refine()
                continue
            half = float(self._pending.pop(0))
            self._tried[half] = self._solve(half)[0]
        return False

    def _refine(self) -> None:
        """Queue the vertex of the parabola through the best grid cell and its neighbours."""
        self._refined = True
        halves = sorted(self._tried)
        k = int(np.argmin([self._tried[h] for h in halves]))
        if 0 < k < len(halves) - 1:
            (h0, h1, h2) = halves[k - 1: k + 2]
            s0, s1, s2 = (self._tried[h] for h in (h0, h1, h2))
            curvature = s0 - 2.0 * s1 + s2
            if curvature > 0.0:
                self._pending.append(h1 + 0.5 * (h1 - h0) * (s0 - s2) / curvature)

    def _finish(self) -> None:
        half = min(self._tried, key=self._tried.get)
        ssr, (a, b, offset, drift), states, residual = self._solve(half)
        gain = a + b
        self.result = PlayFit(
            width=float(b / gain) if gain else math.nan, span=2.0 * half, gain=float(gain),
            offset=float(offset), drift=float(drift),
            residual_rms=math.sqrt(ssr / len(self.positions)),
            play_end=float(states[-1]), samples=len(self.positions),
            noise_rms=float(np.std(np.diff(residual)) / math.sqrt(2.0)))

    @property
    def at_limit(self) -> bool:
        """Whether the best half-width is the largest tried (the span may be larger)."""
        return self.result is not None and self.result.span / 2.0 >= max(self._tried) - 1e-15
