"""Automation ``survey``: Tip I measures the tops of the spheres a stacking task places onto.

A sphere set down into the pocket of three others stays where it first touches them (their
contact adheres), so its error is the error of the pocket the supervisor resolves from
their estimates, and the pocket is most sensitive to their radii: each support's height
is its radius, and its reach ``r + r₄``. An alignment fits a radius from the contour of
one height (``sphere_size``), into which an error of the tip's height or of the gap enters
three- to fourfold (``∂R/∂h = (h − R)/(h + g)``, ``∂R/∂g = −(R + g)/(h + g)``; bench
pyramid seeds 15, 20: supports 55 and 106 nm small, 2.5–3.2 σ of the fit's σ). The top of
a sphere on the substrate is twice its radius above it, and lies flat: a tip 100 nm off its
axis reads it 2 nm low. So, after coarse positioning found the substrate under Tip I
(``task.notes["touch_z_I"]``, the motorized z of the touch) and identified its amplitude
curve, Tip I (the motorized stage, closed loop) backs off ``survey.back_off`` along −x,
rises to ``survey.clearance`` above the highest estimated top (3σ included), and for each
support in turn travels over its estimated centre, comes down to ``clearance`` above its
estimated top at ``survey.speed``, then descends at the approach speeds (slowing once the
amplitude drops ``detect_drop``) until the amplitude is ``survey.touch_share`` of ``A0`` —
tapping, never pressing (a pressed sphere rolls) — holds there ``settle``, and averages the
amplitude and the readback for ``average``: the top's height above the substrate is that
readback less the touch less the gap the curve reads (``measurements.surveyed``). Then it
rises again; after the last it returns the way it came and fires ``surveyed``.

Fails with a ``RigFault`` naming the sphere when a descent goes ``survey.reach`` below the
estimated top's 3σ without the touch, when Tip I meets a surface while it travels, or, on
its first tick, when the task has no touch or amplitude curve for Tip I.
"""

from __future__ import annotations

import math

from dualtip.supervisor.estimation import measurements
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.faults import RigFault
from dualtip.supervisor.tick.motion import AxisMove, start_point
from dualtip.supervisor.tick.signals import Signals

__all__ = ["SIGMAS", "Survey", "supports"]

SIGMAS = 3.0
"""How many σ of an estimated top the clearances and the reach allow for."""
TOUCH_SAMPLES = 3
"""Consecutive samples at or below the touch amplitude that end a descent (one noisy sample
cannot)."""


def supports(run: RunContext, t: float) -> list[tuple[str, tuple[float, float], float, float]]:
    """``(sphere id, (x, y), estimated top height above the substrate, its σ)`` (m) of the
    spheres the task's pocket names that rest on the substrate by the estimate (centre
    within 3σ of its radius, the centre's σ aged by the drift to ``t``, s); a sphere resting
    on others has a top that is not ``2r``."""
    scene = run.scene
    found = []
    for name in run.task.task.target.spheres:
        (x, y, z), radius = scene.centre(name), scene.radius(name)
        sigma = math.hypot(scene.sigma(name, t)[2], scene.radius_sigma(name))
        if abs(z - radius) <= SIGMAS * sigma:
            found.append((name, (x, y), z + radius, sigma))
    return found


class Survey:
    """The motions and readings of the module's docstring, one step at a time."""

    def __init__(self, spec: LeafSpec, run: RunContext, reading: Reading):
        task = run.task
        self.run, self.config, self.alignment = run, run.config.survey, run.config.alignment
        self.touch_z = task.notes.get("touch_z_I")
        self.free = task.free_amplitude.get("I")
        self.refused = None
        if self.touch_z is None or self.free is None or "I" not in task.amplitude_curves:
            self.refused = (f"cannot survey the spheres under sphere {task.task.sphere}'s "
                            "pocket: coarse positioning left no substrate touch or amplitude "
                            "curve for Tip I")
            self.touch_z, self.free = 0.0, math.nan
        self.setpoint = start_point(run, "motorized", reading)
        self.home = tuple(self.setpoint)
        origin = measurements.tip_I_origin(run, reading.motorized)
        self.offset = (reading.nanostage[0] - origin[0] + reading.motorized[0],
                       reading.nanostage[1] - origin[1] + reading.motorized[1])
        """Motorized x–y (m) that puts Tip I over the sample frame's origin."""
        self.tops = supports(run, reading.t)
        highest = max((top + SIGMAS * sigma for _, _, top, sigma in self.tops), default=0.0)
        self.clear_z = self.touch_z + highest + self.config.clearance
        self.moves = self._plan()
        self.index = -1
        self.step = "move"
        self.move: AxisMove | None = None
        self.count = self.elapsed = self.z_sum = self.a_sum = 0.0
        self.low = 0
        self.speed = self.alignment.approach_speed
        self.top = self.tops[0] if self.tops else None

    def _plan(self) -> list:
        """The motions in order: ``(axis, target)`` moves and ``("top", i)`` readings."""
        back_x = self.home[0] - self.config.back_off
        plan: list = [(0, back_x), (2, self.clear_z)]
        for i, (_, (x, y), top, _) in enumerate(self.tops):
            plan += [(0, x + self.offset[0]), (1, y + self.offset[1]),
                     (2, self.touch_z + top + self.config.clearance), ("top", i),
                     (2, self.clear_z)]
        plan += [(1, self.home[1]), (0, back_x), (2, self.home[2]), (0, self.home[0])]
        return plan

    def __call__(self, reading: Reading, sig: Signals, cmd: Command, dt: float) -> str | None:
        if self.refused is not None:
            raise RigFault(self.refused)
        if self.step == "move":
            return self._moving(sig, cmd, dt)
        if self.step == "descend":
            self._descend(reading, sig, dt)
        else:
            self._read(reading, sig, dt)
        cmd.setpoint[:] = self.setpoint
        return None

    def _moving(self, sig: Signals, cmd: Command, dt: float) -> str | None:
        travelling = self.move is not None and self.move.axis != 2
        if travelling and sig.amplitude < self.free - self.alignment.detect_drop:
            raise RigFault(f"Tip I met a surface while travelling between the tops of the "
                           f"spheres under sphere {self.run.task.task.sphere} (amplitude "
                           f"{sig.amplitude * 1e9:.0f} nm, free {self.free * 1e9:.0f} nm)")
        if self.move is None or self.move.advance(cmd, dt):
            return self._next(cmd)
        return None

    def _next(self, cmd: Command) -> str | None:
        self.index += 1
        if self.index >= len(self.moves):
            cmd.setpoint[:] = self.setpoint
            return "surveyed"
        axis, target = self.moves[self.index]
        if axis == "top":
            self.step, self.low, self.speed = "descend", 0, self.alignment.approach_speed
            self.top = self.tops[target]
            cmd.setpoint[:] = self.setpoint
            return None
        self.move = AxisMove(self.setpoint, axis, target, self.config.speed, 0.0)
        cmd.setpoint[:] = self.setpoint
        return None

    def _descend(self, reading: Reading, sig: Signals, dt: float) -> None:
        name, _, top, sigma = self.top
        amplitude = sig.amplitude
        if amplitude < self.free - self.alignment.detect_drop:
            self.speed = self.alignment.curve_speed
        self.low = self.low + 1 if amplitude <= self.config.touch_share * self.free else 0
        if self.low >= TOUCH_SAMPLES:
            self.step, self.elapsed = "read", 0.0
            self.count = self.z_sum = self.a_sum = 0.0
            return
        floor = self.touch_z + top - SIGMAS * sigma - self.config.reach
        if self.setpoint[2] < floor:
            raise RigFault(f"Tip I found no top of sphere {name} within "
                           f"{(SIGMAS * sigma + self.config.reach) * 1e9:.0f} nm below its "
                           f"estimated top ({top * 1e6:.3f} µm above the substrate): the "
                           "sphere is not where the scene estimate has it")
        self.setpoint[2] -= self.speed * dt

    def _read(self, reading: Reading, sig: Signals, dt: float) -> None:
        self.elapsed += dt
        config = self.config
        if self.elapsed <= config.settle:
            return
        self.count += 1
        self.z_sum += reading.motorized[2]
        self.a_sum += sig.amplitude
        if self.elapsed < config.settle + config.average:
            return
        gap = measurements.gap(self.run.task, "I", self.a_sum / self.count)
        height = self.z_sum / self.count - self.touch_z - gap
        measurements.surveyed(self.run, self.top[0], height, sig.t)
        self.step, self.move = "move", None
