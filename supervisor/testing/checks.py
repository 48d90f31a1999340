"""Conformance and bring-up checks a rig adapter must pass before a protocol runs on it.

Each check drives a ``Setup`` the way the loop does — read, move through the supervisor's
safety clamp, render a force, wait for the next tick on the setup's own clock at rig.yaml's
rate — without the supervisor, and returns an ``Outcome``: ``pass``, ``FAIL``, or ``skip``
(nothing to verify on this adapter; the detail says why). ``run_checks`` runs them in order;
``dualtip check --rig NAME`` prints them as a table; ``RigConformance``
(``dualtip.supervisor.testing.suite``) runs each as a pytest test on a lab's adapter.

On hardware, before running: the tips retracted far from the sample, nothing in the stages'
way (each closed-loop stage moves by a few hundred times its resolution and back), the
handle held lightly with its dead-man button pressed (the checks render at most
``GENTLE_FORCE`` N).

Optional capabilities the checks use when an adapter has them: ``rig.readbacks`` (the
actuators whose readback follows their set-points; default: rig.yaml's closed-loop stages),
``rig.device_travel(actuator)`` (the device's own range, m per axis), ``rig.devices`` (what
each device said it is, by role: printed) and ``haptic.rendered_force()``
(``dualtip.supervisor.rig.ForceReadback``).
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass

from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.rig import Clock, Console, ForceReadback, Haptic, Rig, Setup
from dualtip.supervisor.tick.context import Command
from dualtip.supervisor.tick.safety import Safety

__all__ = ["CHECKS", "GENTLE_FORCE", "Bench", "Outcome", "readbacks", "run_checks"]

GENTLE_FORCE = 0.25
"""N per axis: the largest force a check renders on the handle."""
REST_TICKS = 20
SETTLE_TIME = 0.2
"""s a stage is given to settle on a set-point before its readback is compared."""
FORCE_TOLERANCE = (0.1, 0.01)
"""A rendered force within 10 % + 0.01 N of the one commanded."""


@dataclass(frozen=True, slots=True)
class Outcome:
    """One check's result: ``status`` is ``pass``, ``FAIL`` or ``skip``."""

    check: str
    status: str
    detail: str

    @property
    def passed(self) -> bool:
        return self.status != "FAIL"


@dataclass(frozen=True, slots=True)
class Sample:
    """What one tick read: time (s), readbacks (m), handle (m), rendered force (N) or None,
    the read's duration (s, on the setup's clock: real on a wall clock), whether every value
    was finite, the device fault if any."""

    t: float
    nanostage: tuple[float, float, float]
    motorized: tuple[float, float, float]
    handle: tuple[float, float, float]
    rendered: tuple[float, float, float] | None
    cost: float
    finite: bool
    fault: str | None

    def position(self, actuator: str) -> tuple[float, float, float]:
        return getattr(self, actuator)


def readbacks(rig: Rig, config: RigConfig) -> frozenset[str]:
    """Actuators whose readback follows their set-points: as the rig declares
    (``rig.readbacks``), else rig.yaml's closed-loop stages."""
    declared = getattr(rig, "readbacks", None)
    if declared is not None:
        return frozenset(declared)
    return frozenset(a for a in ("nanostage", "motorized") if getattr(config.stages, a).closed_loop)


def _finite(*values: float) -> bool:
    try:
        return math.isfinite(math.fsum(values))
    except (TypeError, ValueError):
        return False


class Bench:
    """A setup driven tick by tick at ``config.rate``, set-points through ``Safety``; the
    sample read on construction is the first tick's (as the loop does)."""

    def __init__(self, setup: Setup, config: RigConfig):
        self.setup, self.config = setup, config
        self.dt = 1.0 / config.rate
        self.safety = Safety(config)
        self.command = Command()
        self.readbacks = readbacks(setup.rig, config)
        self.force_readback = isinstance(setup.haptic, ForceReadback)
        first = self._first = setup.rig.read()
        self.sent = {"nanostage": list(first.nanostage), "motorized": list(first.motorized),
                     "piezotube": [0.0, 0.0, 0.0]}
        self.start = {name: tuple(values) for name, values in self.sent.items()}
        self.deadline = setup.clock.now()

    def tick(self, actuator: str | None = None, target=None, force=(0.0, 0.0, 0.0)) -> Sample:
        """Read, send ``target`` (m) to ``actuator`` and ``force`` (N) to the handle, both
        through the supervisor's clamp, then wait for the next tick."""
        setup, cmd = self.setup, self.command
        began = setup.clock.now()
        r, self._first = self._first or setup.rig.read(), None
        cost = setup.clock.now() - began
        n, m = r.nanostage, r.motorized
        handle = setup.haptic.position()
        finite = _finite(r.t, r.amplitude_I, r.amplitude_II, r.deflection_I, r.deflection_II,
                         *n, *m, *handle)
        cmd.actuator = actuator
        if actuator is not None:
            cmd.setpoint[:] = target
        cmd.force[:] = force
        self.safety.apply(cmd, self.sent)
        if cmd.actuator is not None:
            setup.rig.move(cmd.actuator, *cmd.setpoint)
            self.sent[cmd.actuator][:] = cmd.setpoint
        setup.haptic.apply_force(*cmd.force)
        rendered = setup.haptic.rendered_force() if self.force_readback else None
        self.deadline += self.dt
        setup.clock.wait_until(self.deadline)
        return Sample(r.t, (n[0], n[1], n[2]), (m[0], m[1], m[2]),
                      (handle[0], handle[1], handle[2]), rendered, cost, finite, r.fault)

    def hold_at(self, actuator: str, target, seconds: float) -> list[Sample]:
        """Command ``target`` for ``seconds`` (the clamp ramps it at ``max_step`` a tick)."""
        return [self.tick(actuator, target) for _ in range(max(1, round(seconds / self.dt)))]

    def rest(self, ticks: int = REST_TICKS) -> list[Sample]:
        return [self.tick() for _ in range(ticks)]

    def tolerance(self, actuator: str, samples: list[Sample]) -> float:
        """A readback's tolerance, m: its resolution or 4 × its noise at rest."""
        noise = max(statistics.pstdev(s.position(actuator)[axis] for s in samples)
                    for axis in range(3))
        return max(getattr(self.config.stages, actuator).resolution, 4.0 * noise)

    def small_step(self, actuator: str, tolerance: float) -> float:
        """A safe test move, m: well above the tolerance, far inside the travel."""
        stage = getattr(self.config.stages, actuator)
        return min(max(100.0 * stage.resolution, 10.0 * tolerance), min(stage.travel) / 100.0)

    def away(self, actuator: str, step: float) -> list[float]:
        """The start moved by ``step`` on every axis, towards the travel's centre."""
        travel = getattr(self.config.stages, actuator).travel
        start = self.start[actuator]
        return [s - step if s + step > t / 2.0 else s + step for s, t in zip(start, travel,
                                                                              strict=True)]


def _length(value: float) -> str:
    magnitude = abs(value)
    if magnitude >= 1e-3:
        return f"{value * 1e3:.3g} mm"
    if magnitude >= 1e-6:
        return f"{value * 1e6:.3g} µm"
    return f"{value * 1e9:.3g} nm"


def capabilities(bench: Bench) -> Outcome:
    setup = bench.setup
    missing = [f"{part} is not a {protocol.__name__}"
               for part, protocol in (("rig", Rig), ("haptic", Haptic), ("console", Console),
                                      ("clock", Clock))
               if not isinstance(getattr(setup, part), protocol)]
    if missing:
        return Outcome("capabilities", "FAIL", "; ".join(missing))
    clock = "wall clock" if setup.clock.realtime else "virtual clock"
    followed = ", ".join(sorted(bench.readbacks)) or "none"
    force = "yes" if bench.force_readback else "no"
    devices = getattr(setup.rig, "devices", None) or {}
    named = "".join(f"; {role}: {name}" for role, name in devices.items())
    return Outcome("capabilities", "pass", f"Rig, Haptic, Console, Clock ({clock}); readbacks "
                   f"following commands: {followed}; force readback: {force}{named}")


def reads(bench: Bench, ticks: int = 200) -> Outcome:
    """Samples arrive once a tick, at the rate, finite, never stale, no device fault."""
    samples = bench.rest(ticks)
    fault = next((s.fault for s in samples if s.fault is not None), None)
    if fault is not None:
        return Outcome("reads", "FAIL", f"device fault: {fault}")
    bad = sum(not s.finite for s in samples)
    stale = sum(b.t <= a.t for a, b in itertools.pairwise(samples))
    period = statistics.median(b.t - a.t for a, b in itertools.pairwise(samples))
    detail = (f"{ticks} samples, Δt {period * 1e3:.3f} ms (expected {bench.dt * 1e3:g} ms), "
              f"{stale} stale, {bad} not finite")
    ok = not bad and not stale and abs(period - bench.dt) <= 0.05 * bench.dt
    if bench.setup.clock.realtime:
        costs = sorted(s.cost for s in samples)
        slowest = costs[min(len(costs) - 1, int(0.99 * len(costs)))]
        detail += f", read ≤ {slowest * 1e6:.0f} µs (p99; budget {bench.dt * 5e5:.0f} µs)"
        ok = ok and slowest <= bench.dt / 2.0
    return Outcome("reads", "pass" if ok else "FAIL", detail)


def move(bench: Bench, actuator: str) -> Outcome:
    """A small move and back, each read back within the stage's tolerance."""
    name = f"move {actuator}"
    if actuator not in bench.readbacks:
        step = bench.small_step(actuator, 0.0)
        bench.hold_at(actuator, bench.away(actuator, step), 5 * bench.dt)
        bench.hold_at(actuator, bench.start[actuator], 5 * bench.dt)
        why = ("open loop" if not getattr(bench.config.stages, actuator).closed_loop
               else "the adapter's readback does not follow commands")
        return Outcome(name, "skip", f"sent {_length(step)} on x, y, z and back; {why}: "
                       "nothing read back")
    tolerance = bench.tolerance(actuator, bench.rest())
    step = bench.small_step(actuator, tolerance)
    errors = []
    for target in (bench.away(actuator, step), list(bench.start[actuator])):
        bench.hold_at(actuator, target, SETTLE_TIME)
        window = bench.hold_at(actuator, target, REST_TICKS * bench.dt)
        errors.append(max(abs(_mean(window, actuator, axis) - target[axis])
                          for axis in range(3)))
    worst = max(errors)
    status = "pass" if worst <= tolerance else "FAIL"
    return Outcome(name, status, f"{_length(step)} on x, y, z and back, read back within "
                   f"{_length(worst)} (tolerance {_length(tolerance)})")


def _mean(samples: list[Sample], actuator: str, axis: int) -> float:
    return statistics.fmean(s.position(actuator)[axis] for s in samples)


def _handle_ok(bench: Bench, samples: list[Sample]) -> str | None:
    bounds = bench.config.haptic.workspace
    for s in samples:
        if not s.finite:
            return "a sample or the handle position was not finite"
        if s.fault is not None:
            return f"device fault: {s.fault}"
        if any(abs(p) > b * (1.0 + 1e-9) for p, b in zip(s.handle, bounds, strict=True)):
            return f"handle at {s.handle} outside the workspace ±{bounds}"
    return None


def zero_force(bench: Bench, ticks: int = 100) -> Outcome:
    """Zero force rendered: the handle stays finite and within its workspace; where the
    device reports its force, it renders none."""
    samples = bench.rest(ticks)
    problem = _handle_ok(bench, samples)
    if problem is not None:
        return Outcome("zero force", "FAIL", problem)
    if not bench.force_readback:
        return Outcome("zero force", "pass", f"{ticks} ticks; no force readback: rendered "
                       "force not verified")
    worst = max(max(abs(f) for f in s.rendered) for s in samples)
    status = "pass" if worst <= FORCE_TOLERANCE[1] else "FAIL"
    return Outcome("zero force", status, f"{ticks} ticks, rendered ≤ {worst:.3f} N")


def spring(bench: Bench, stiffness: float = 20.0, offset: float = 5e-3,
           seconds: float = 1.0) -> Outcome:
    """A gentle spring (``stiffness`` N/m, centre ``offset`` m along +x from where the handle
    starts, at most ``GENTLE_FORCE`` N): the rendered force follows the commanded one."""
    start = bench.tick().handle
    centre = (start[0] + offset, start[1], start[2])
    samples, commanded = [], []
    force = (0.0, 0.0, 0.0)
    for _ in range(max(10, round(seconds / bench.dt))):
        sample = bench.tick(force=force)
        samples.append(sample)
        commanded.append(force)
        force = tuple(min(max(-stiffness * (p - c), -GENTLE_FORCE), GENTLE_FORCE)
                      for p, c in zip(sample.handle, centre, strict=True))
    bench.rest(1)
    problem = _handle_ok(bench, samples)
    first = stiffness * offset
    if problem is not None:
        return Outcome("spring", "FAIL", problem)
    detail = f"{stiffness:g} N/m towards +x, {min(first, GENTLE_FORCE):.2f} N at first"
    if not bench.force_readback:
        return Outcome("spring", "pass", f"{detail}; no force readback: rendered force not "
                       "verified")
    tail = max(1, len(samples) // 10)
    relative, absolute = FORCE_TOLERANCE
    deviation, excess = 0.0, -math.inf
    for sample, wanted in zip(samples[-tail:], commanded[-tail:], strict=True):
        for rendered, command in zip(sample.rendered, wanted, strict=True):
            deviation = max(deviation, abs(rendered - command))
            excess = max(excess, abs(rendered - command) - relative * abs(command) - absolute)
    status = "pass" if excess <= 0.0 else "FAIL"
    return Outcome("spring", status, f"{detail}; rendered within {deviation:.3f} N of the "
                   f"commanded force (allowed {relative:.0%} + {absolute:g} N)")


def hold(bench: Bench) -> Outcome:
    """``stop`` during a move: each closed-loop stage then holds where it stopped (its mean
    readback over the last ticks of a window within tolerance of the first ticks')."""
    drifts, tolerances = [], []
    moving = sorted(bench.readbacks)
    tolerance = {a: bench.tolerance(a, bench.rest()) for a in moving}
    for actuator in moving:
        bench.tick(actuator, bench.away(actuator, bench.small_step(actuator, tolerance[actuator])))
    bench.setup.rig.stop()
    bench.rest()
    window = bench.rest(5 * REST_TICKS)
    samples_ok = _handle_ok(bench, window)
    for actuator in moving:
        drifts.append(max(abs(_mean(window[-REST_TICKS:], actuator, axis)
                              - _mean(window[:REST_TICKS], actuator, axis)) for axis in range(3)))
        tolerances.append(tolerance[actuator])
    for actuator in moving:
        bench.sent[actuator][:] = window[-1].position(actuator)
        bench.hold_at(actuator, bench.start[actuator], SETTLE_TIME)
    if samples_ok is not None:
        return Outcome("stop and hold", "FAIL", samples_ok)
    if not moving:
        return Outcome("stop and hold", "skip", "stop() accepted; no readback to see a stage "
                       "hold")
    held = all(d <= t for d, t in zip(drifts, tolerances, strict=True))
    detail = ", ".join(f"{a} drifted {_length(d)} (tolerance {_length(t)})"
                       for a, d, t in zip(moving, drifts, tolerances, strict=True))
    return Outcome("stop and hold", "pass" if held else "FAIL", f"after stop(): {detail}")


def limits(bench: Bench) -> Outcome:
    """Set-points beyond the travel and forces beyond the limit never reach the adapter
    (the supervisor's clamp); the travel rig.yaml gives lies within each device's own
    range, where the adapter reports it."""
    config, problems, verified = bench.config, [], []
    for actuator in ("nanostage", "motorized", "piezotube"):
        stage = getattr(config.stages, actuator)
        cmd = Command(actuator=actuator,
                      setpoint=[s + 10.0 * t for s, t in zip(bench.start[actuator], stage.travel,
                                                             strict=True)],
                      force=[10.0, -10.0, 10.0])
        last = {name: list(values) for name, values in bench.sent.items()}
        bench.safety.apply(cmd, last)
        inside = all(abs(v) <= t / 2.0 * (1 + 1e-12) and abs(v - p) <= stage.max_step * (1 + 1e-9)
                     for v, t, p in zip(cmd.setpoint, stage.travel, last[actuator], strict=True))
        if not inside or max(abs(f) for f in cmd.force) > bench.safety.force_limit:
            problems.append(f"the clamp let a {actuator} set-point or a force through")
        report = getattr(bench.setup.rig, "device_travel", None)
        ranges = report(actuator) if report is not None else None
        if ranges is None:
            continue
        verified.append(actuator)
        for axis, ((low, high), travel) in enumerate(zip(ranges, stage.travel, strict=True)):
            if low > -travel / 2.0 + 1e-12 or high < travel / 2.0 - 1e-12:
                problems.append(f"{actuator} {'xyz'[axis]}: rig.yaml's travel ±"
                                f"{_length(travel / 2.0)} exceeds the device's range "
                                f"{_length(low)} … {_length(high)}")
    if problems:
        return Outcome("limits", "FAIL", "; ".join(problems))
    devices = (f"rig.yaml's travel within the device range of {', '.join(verified)}"
               if verified else "device ranges not reported by the adapter")
    return Outcome("limits", "pass", f"beyond-travel set-points and a 10 N force clamped "
                   f"before the adapter; {devices}")


CHECKS: tuple[tuple[str, Callable[[Bench], Outcome]], ...] = (
    ("capabilities", capabilities),
    ("reads", reads),
    ("move nanostage", lambda b: move(b, "nanostage")),
    ("move motorized", lambda b: move(b, "motorized")),
    ("move piezotube", lambda b: move(b, "piezotube")),
    ("zero force", zero_force),
    ("spring", spring),
    ("stop and hold", hold),
    ("limits", limits),
)
"""Every check, by name, in the order ``run_checks`` runs them."""


def run_checks(setup: Setup, config: RigConfig,
               only: tuple[str, ...] | None = None) -> list[Outcome]:
    """Run the checks (those named in ``only``, or all) on ``setup``; a check that raises is
    a FAIL naming the exception. The handle is left at zero force."""
    bench = Bench(setup, config)
    outcomes = []
    for name, check in CHECKS:
        if only is not None and name not in only:
            continue
        setup.console.show("check", f"conformance check: {name} (tips retracted, handle "
                           "held lightly, button pressed)")
        try:
            outcomes.append(check(bench))
        except Exception as exc:  # an adapter that raises fails its check
            outcomes.append(Outcome(name, "FAIL", f"{type(exc).__name__}: {exc}"))
    setup.haptic.apply_force(0.0, 0.0, 0.0)
    return outcomes
