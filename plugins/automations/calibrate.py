"""Automation ``calibrate``: the piezotube identified on the rig during coarse positioning.

The supervisor compensates Tip II's open-loop tube with a play model
(``dualtip.supervisor.estimation.hysteresis``); rig.yaml's ``piezotube_model`` is only the
last calibration. Once per run, with Tip II just set ``h0`` over the bare substrate beside
the sphere (``retractII``), this leaf measures the tube against the one closed-loop ruler
under it, the nanostage (it moves the sample, readback to 0.1 nm):

1. **Acquire.** The nanostage raises the sample until Tip II's amplitude reads the gap
   ``calibration.level`` (through Tip II's amplitude curve from its approach).
2. **Sweep.** The tube is driven down, up and down again by ``calibration.leg`` at
   ``calibration.speed`` (intended positions through the present model; the commands
   actually sent are what is fitted) while the nanostage follows it, servoing the amplitude
   to the level (a feed-forward of the tube's intended motion plus a proportional
   correction). The tube's position relative to the sample is then the stage's readback
   plus the gap the amplitude means, every tick, whatever the servo's lag: ``y = s + g(A)``.
   The automation drives the two actuators on alternate ticks (each at 500 Hz).
3. **Fit.** `dualtip.supervisor.estimation.play_fit.PlayFitter` fits width, span and gain
   (plus offset and drift) to the up and down legs, the first down leg having saturated the
   play, off the tick (``dualtip.supervisor.tick.offload``; ≈ 8–25 ms of CPU in all), the
   servo holding meanwhile. Its result is taken on the tick the fitter, run at
   ``CANDIDATES`` per tick on the tick, would have finished on (`fit_play`'s ``ticks``:
   19 for the default sweep, whatever the rate) — on exactly that tick on a virtual clock,
   so a seeded run is the one it was with the fit on the tick; on the first tick from then
   on that has it on the wall clock.
4. **Apply and return.** An accepted fit replaces the compensation's model and play state
   (`PlayInverse.update`); the set-points are re-based on the new model's belief of where
   the tube is, so nothing jumps. Tip II's amplitude curve from the first approach, read in
   the old model's lengths, is rescaled by the gain ratio. The nanostage then goes back to
   where it was and the tube to ``h0`` above the substrate, both along one ramp (the gap
   moves monotonically between its two ends), and ``calibrated`` fires.

The result, or why it was refused (misfit above ``calibration.max_residual`` or above the
residuals' white noise, a span at the sweep's limit, a width, span or gain out of range), is
the run's ``calibration["piezotube"]`` (the summary's ``calibration``). Once identified, later tasks
pass through at once (a refused identification is tried again in the next task), and so
does a run with ``calibration.enabled: false``.

Geometry and safety: the tube moves only in z and the sample only in z, the gap under
Tip II stays near the level (≈ 150 nm: the tip never touches), and Tip II is where the
operator set it, ``coarse_clearance`` beside the sphere's equator. Tip I is still at the
height the operator judged by eye (≈ 2.5 µm, ± the microscope's 0.5 µm), so the sweep goes
down first: the sample rises only to bring Tip II to the level (≈ 0.4 µm) and otherwise
moves down, away from Tip I; if Tip I's amplitude drops ``detect_drop`` below what it read at
the start all the same, the calibration is given up. Duration: the three legs at
5 µm/s (0.9 s) plus acquiring, fitting and returning, ≈ 1.3 s simulated.

Errors: the fit's (a few nm rms of amplitude noise over ≈ 900 samples: width and gain to
≈ 1e-3), the amplitude curve's slope error times the servo's lag (< 1 nm), the sample's
random drift (≈ 1 nm), and that only z is measured: the tube's x and y are assumed to share
its z model (a real tube's lateral and vertical gains differ; measuring them would need a
lateral reference).
"""

from __future__ import annotations

import math

import numpy as np
from dualtip.supervisor.estimation.play_fit import CANDIDATES, PlayFit, PlayFitter
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.offload import Job
from dualtip.supervisor.tick.signals import Signals

__all__ = ["CANDIDATES", "Calibrate", "fit_play"]

SERVO_GAIN = 0.3
"""Fraction of the gap error the nanostage corrects per update (every 2 ticks)."""
ACQUIRE_SPEED = 5e-6
"""m/s: fastest motion of the nanostage while acquiring the level."""
ON_LEVEL = 3e-9
"""m: gap error within which the servo counts as on the level ..."""
ON_LEVEL_UPDATES = 10
"""... for this many consecutive updates before the sweep starts."""
WIDTH_RANGE = (0.0, 0.5)
GAIN_RANGE = (0.7, 1.3)
SPAN_RANGE = (0.5, 2.0)
"""Plausible widths, gains, and spans (relative to the model's before); beyond them the
identification is refused. A sweep whose legs barely exceed the tube's span fits a tiny
span with a low gain as well as the true one (too little of the data is saturated): the
span's range refuses that."""
MISFIT = 1.15
"""Largest ratio of the fit's rms residual to its white part: above, the model does not
describe the data (e.g. a span beyond the sweep's reach)."""
SETTLE = 0.02
"""s: wait at the end before ``calibrated``."""


def fit_play(samples: np.ndarray, first: int, curve,
             max_span: float) -> tuple[PlayFit, bool, int]:
    """The sweep's play fit, off the tick (≈ 0.6 ms to set up, 8–25 ms to run): from the
    sweep's ``samples`` (rows: command, nanostage readback, amplitude, time), the first
    (down) leg's end ``first`` and Tip II's amplitude ``curve``, the fitted data start at the
    first leg's lowest command (the play saturated); half-widths up to ``max_span/2`` (m).
    Returns the fit, whether its span is at the limit tried (`PlayFitter.at_limit`) and the
    ticks it takes at ``CANDIDATES`` evaluations a tick (a small reply: the fitter's arrays
    stay in the helper)."""
    bottom = int(np.argmin(samples[: first + 4, 0]))
    commands, stage, amplitude, times = samples[bottom:].T
    positions = stage + curve.gap(amplitude)
    fitter = PlayFitter(commands, positions, times, turn=float(commands[0]),
                        rising_before=False, max_span=max_span)
    ticks = 1
    while not fitter.advance(CANDIDATES):
        ticks += 1
    return fitter.result, fitter.at_limit, ticks


class Calibrate:
    """The ``calibrate`` automation (module docstring): ``calibrated`` when done."""

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        self.run, self.task = run, run.task
        self.config = run.config.calibration
        self.tube = run.piezotube
        self.curve = self.task.amplitude_curves.get("II")
        self.tube_sp = list(run.setpoints["piezotube"])
        self.stage_sp = list(run.setpoints["nanostage"])
        self.stage_start = self.stage_sp[2]
        self.tube_start = self.tube_sp[2]
        self.ticks = 0
        self.stage = "acquire"
        self.free_I = math.nan
        self.on_level = 0
        self.waited = 0.0
        self.skip = self._skip_reason()
        self.level_amplitude = self.per_amplitude = math.nan
        """Tip II's amplitude at the level (m) and the gap per amplitude there, read off the
        curve on the first tick (`_read_level`), not on the entry's: a 4 kHz entry tick has
        no room left for them (≈ 0.1 ms)."""
        self.legs = [self.tube_start - self.config.leg, self.tube_start,
                     self.tube_start - self.config.leg]
        self.leg = 0
        capacity = int(len(self.legs) * self.config.leg / self.config.speed / run.dt) + 64
        self.samples = np.empty((capacity, 4))
        """Per sweep tick: the tube command in effect (m), the nanostage readback (m), Tip
        II's amplitude (m), the time (s)."""
        self.count = 0
        self.first = 0
        self.feed = 0.0
        """m: the tube's intended motion since the last nanostage update."""
        self.fit: PlayFit | None = None
        self.at_limit = False
        """The play fit, once taken, and whether its span is at the limit tried."""
        self.fit_job: Job | None = None
        self.fit_ticks = 0
        """Ticks of the fit stage so far."""
        self.errors: list[float] = []
        self.height: float | None = None

    def _skip_reason(self) -> str | None:
        if not self.config.enabled:
            return "disabled"
        identified = self.run.calibration.get("piezotube")
        if identified is not None and "refused" not in identified:
            return "already identified"
        if self.curve is None:
            return "no amplitude curve for Tip II"
        return None

    # -- the tick ---------------------------------------------------------------------------

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        if self.skip is not None:
            self.task.notes["calibration"] = self.skip
            cmd.setpoint[:] = self.tube_sp
            return "calibrated"
        self.ticks += 1
        if self.free_I != self.free_I:
            self.free_I = sig.amplitude_I
        if self.level_amplitude != self.level_amplitude:
            self._read_level()
        error = (sig.amplitude - self.level_amplitude) * self.per_amplitude
        if self.stage in ("acquire", "sweep", "fit") and self._guard(sig):
            self._begin_return(sig)
        tube_tick = self.ticks % 2 == 0
        if self.stage == "sweep":
            self._record(reading, sig)
        if self.stage == "acquire":
            self._acquire(error, tube_tick)
        elif self.stage == "sweep":
            self._sweep(tube_tick, dt)
        elif self.stage == "fit":
            self.errors.append(error)
            if self._fitted():
                self._apply(sig)
        elif self.stage == "return" and self._return(dt):
            self.waited += dt
            if self.waited >= SETTLE:
                return self._done(tube_tick, cmd)
        if self.stage in ("acquire", "sweep", "fit") and not tube_tick:
            self._servo(error, dt)
        self._write(tube_tick, cmd)
        return None

    def _read_level(self) -> None:
        """The level's amplitude and the gap per amplitude there, from Tip II's curve."""
        self.level_amplitude = self.curve.amplitude(self.config.level)
        self.per_amplitude = 1.0 / max(self.curve.slope(self.level_amplitude), 1e-3)

    def _write(self, tube_tick: bool, cmd: Command) -> None:
        if tube_tick:
            cmd.actuator = "piezotube"
            cmd.setpoint[:] = self.tube_sp
        else:
            cmd.actuator = "nanostage"
            cmd.setpoint[:] = self.stage_sp

    def _done(self, tube_tick: bool, cmd: Command) -> str:
        self._write(tube_tick, cmd)
        if self.height is not None:
            self.task.notes["tip_height_II"] = self.height
        return "calibrated"

    def _guard(self, sig: Signals) -> bool:
        """Tip I senses a surface as the sample rises, or the level is not where Tip II's
        height says."""
        reason = None
        alignment = self.run.config.alignment
        height = self.task.notes.get("tip_height_II", alignment.h0)
        if sig.amplitude_I < self.free_I - alignment.detect_drop:
            reason = "Tip I sensed a surface as the sample rose"
        elif (self.stage == "acquire"
              and self.stage_sp[2] - self.stage_start > height - 0.5 * self.config.level):
            reason = "no level found under Tip II"
        if reason is not None:
            self.run.calibration["piezotube"] = {"refused": reason, "t_s": sig.t}
        return reason is not None

    # -- stages -----------------------------------------------------------------------------

    def _servo(self, error: float, dt: float) -> None:
        """Nanostage update: follow the tube's intended motion, correct the gap error."""
        limit = ACQUIRE_SPEED * 2.0 * dt
        correction = min(max(SERVO_GAIN * error, -limit), limit)
        self.stage_sp[2] += correction + self.feed
        self.feed = 0.0

    def _acquire(self, error: float, tube_tick: bool) -> None:
        if tube_tick:
            return
        self.on_level = self.on_level + 1 if abs(error) < ON_LEVEL else 0
        if self.on_level >= ON_LEVEL_UPDATES:
            self.stage = "sweep"

    def _record(self, reading: Reading, sig: Signals) -> None:
        """One sample: the command in effect is the last one sent (this tick's reading
        shows the tube where it put it)."""
        if self.count == len(self.samples):
            return
        row = self.samples[self.count]
        row[0] = self.tube.sent(2) if self.tube is not None else self.run.setpoints[
            "piezotube"][2]
        row[1], row[2], row[3] = reading.nanostage[2], sig.amplitude, sig.t
        self.count += 1

    def _sweep(self, tube_tick: bool, dt: float) -> None:
        if not tube_tick:
            return
        target = self.legs[self.leg]
        step = self.config.speed * 2.0 * dt
        z = self.tube_sp[2]
        moved = min(max(target - z, -step), step)
        self.tube_sp[2] = z + moved
        self.feed = moved
        if self.tube_sp[2] != target:
            return
        self.leg += 1
        if self.leg == 1:
            self.first = self.count
        elif self.leg == len(self.legs):
            self._begin_fit()

    def _begin_fit(self) -> None:
        """Submit the fit (`fit_play`) of the sweep's samples."""
        self.stage = "fit"
        self.feed = 0.0
        self.fit_job = self.run.offload.submit(fit_play, self.samples[: self.count],
                                               self.first, self.curve,
                                               0.9 * self.config.leg)

    def _fitted(self) -> bool:
        """A tick of the fit stage: whether the fit is in and due (module docstring)."""
        self.fit_ticks += 1
        if not self.run.offload.ready(self.fit_job):
            return False
        fit, at_limit, ticks = self.fit_job.result()
        if self.fit_ticks < ticks:
            return False
        self.fit, self.at_limit = fit, at_limit
        return True

    def _apply(self, sig: Signals) -> None:
        """Accept or refuse the fit; update the compensation; plan the way back."""
        fit, config = self.fit, self.config
        old = self.tube.model if self.tube is not None else (math.nan, math.nan, 1.0)
        entry = {"hysteresis": fit.width, "span_m": fit.span, "gain": fit.gain,
                 "residual_rms_m": fit.residual_rms, "noise_rms_m": fit.noise_rms,
                 "drift_m_s": fit.drift,
                 "samples": fit.samples, "t_s": sig.t, "task": self.task.index,
                 "rig_yaml": {"hysteresis": old[0], "span_m": old[1], "gain": old[2]}}
        reason = None
        span_ratio = fit.span / old[1] if old[1] > 0 else 1.0
        if not (fit.residual_rms <= config.max_residual
                and fit.residual_rms <= MISFIT * fit.noise_rms):
            reason = (f"misfit {fit.residual_rms * 1e9:.1f} nm rms over "
                      f"{fit.noise_rms * 1e9:.1f} nm of noise")
        elif self.at_limit:
            reason = f"span beyond the sweep's reach ({fit.span * 1e6:.2f} µm)"
        elif not (WIDTH_RANGE[0] <= fit.width < WIDTH_RANGE[1]
                  and GAIN_RANGE[0] <= fit.gain <= GAIN_RANGE[1]
                  and SPAN_RANGE[0] <= span_ratio <= SPAN_RANGE[1]):
            reason = (f"width {fit.width:.3f}, span {fit.span * 1e6:.2f} µm or gain "
                      f"{fit.gain:.3f} implausible")
        if reason is not None:
            entry["refused"] = reason
        elif self.tube is not None:
            self.tube.update(width=fit.width, span=fit.span, gain=fit.gain,
                             play={2: fit.play_end})
            belief = [self.tube.position(axis) for axis in range(3)]
            self.run.setpoints["piezotube"][:] = belief
            self.tube_sp[:] = belief
            curve = self.task.amplitude_curves["II"]
            self.task.amplitude_curves["II"] = curve.scaled(fit.gain / old[2])
        entry["applied"] = reason is None and self.tube is not None
        self.run.calibration["piezotube"] = entry
        self._begin_return(sig)

    def _begin_return(self, sig: Signals) -> None:
        """Plan one ramp: the nanostage back to its start, the tube to h0 over the substrate."""
        recent = self.errors[-20:]
        error = (sum(recent) / len(recent) if recent else
                 (sig.amplitude - self.level_amplitude) * self.per_amplitude)
        gap = self.config.level + error
        if sig.amplitude >= self.level_amplitude + 0.5 * (self.curve.amplitudes[-1]
                                                          - self.level_amplitude):
            gap = math.nan  # far from the level (refused while acquiring): keep the tube
        lowered = self.stage_sp[2] - self.stage_start
        h0 = self.run.config.alignment.h0
        rise = 0.0 if gap != gap else h0 - gap - lowered
        self.height = None if gap != gap else h0
        self.ramp = (list(self.tube_sp), self.tube_sp[2] + rise, self.stage_sp[2])
        speed = self.config.speed
        self.ramp_time = max(abs(rise), abs(lowered)) / speed
        self.ramped = 0.0
        self.stage = "return"

    def _return(self, dt: float) -> bool:
        start, tube_end, stage_from = self.ramp
        self.ramped = min(self.ramp_time, self.ramped + dt)
        fraction = self.ramped / self.ramp_time if self.ramp_time > 0 else 1.0
        self.tube_sp[2] = start[2] + fraction * (tube_end - start[2])
        self.stage_sp[2] = stage_from + fraction * (self.stage_start - stage_from)
        return fraction >= 1.0
