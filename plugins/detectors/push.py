"""Detector ``pushed`` of the push task (``dualtip.plugins.phases.push``)."""

from __future__ import annotations

import math

from dualtip.supervisor.estimation import measurements
from dualtip.supervisor.estimation.target_spread import target_sigma
from dualtip.supervisor.estimation.targets import references
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["LATCH", "LEVEL_GAIN", "LEVEL_WINDOWS", "ROLLING", "SLIDE_LATCHES", "TOUCH_WINDOWS",
           "pushed"]

LATCH = 10
"""Samples averaged per centre estimate (2 nm amplitude noise → < 1 nm)."""
ROLLING = 100e-9
"""m: the sphere is rolling ahead of the tip once its followed centre has advanced this far
from the first estimate; only then is the amplitude's rolling level learnt."""
LEVEL_WINDOWS = 5
"""Windows of ``LATCH`` samples that make the rolling level before a touch can be felt."""
LEVEL_GAIN = 0.1
"""Share of each window's mean amplitude taken into the rolling level (it follows slow
changes of the press over ≈ 10 windows, 0.1 s)."""
TOUCH_WINDOWS = 3
"""Windows ``push.touch_drop`` below the rolling level that make a touch."""
SLIDE_LATCHES = 3
"""Windows of ``LATCH`` samples that make one long window, ``push.slide_drop`` below its own
rolling level (30 samples: 0.37 nm rms of its mean at 2 nm a sample)."""


def pushed(spec: LeafSpec, run: RunContext):
    """Fires ``pushed`` when the sphere, followed from the amplitude, touches what it was
    pushed to, or at the latest when its centre reaches the task's target in x plus
    ``push.overshoot``.

    Everything comes from the scene estimate. A target relative to other spheres is resolved
    again here: where the sphere's line, just measured by Tip I's alignment, meets them. The
    amplitude gives the gap ``g`` between the tip and the sphere (``measurements.gap``, through
    Tip I's identified amplitude curve: a tapping tip nudges the sphere ahead of it, keeping
    about the residual amplitude's gap),
    so the centre lies ``√((R + g)² − (R − h)²)`` ahead of the tip along x (``R`` the
    estimated radius, ``h`` the tip's measured height above the substrate; the tip is on
    the grasp line). Tip I is at ``−nanostage`` plus its frame's origin, measured at its
    alignment. The mean of ``LATCH`` successive estimates is one window.

    **The touch is measured.** While the sphere rolls ahead of the tip the amplitude holds
    a steady level (the press that overcomes rolling resistance); when the sphere meets one
    it cannot roll through, the tip presses into it and the amplitude falls (``_felt``).
    Then the sphere is where its centre was followed to, on its line (``measurements.pushed``
    with ``touched``): the target, resolved from estimates good to 40–90 nm (each radius
    fitted at one height, the neighbours' positions), may lie past the true touch, and a
    sphere pushed on past it slides along the sphere it met (bench pyramid seeds 18 and 29:
    66 and 30 nm past, 219 and 287 nm sideways). Two touches are felt: met head-on (within
    the friction cone) the sphere jams and the amplitude falls fast, ``push.touch_drop`` in
    windows of ``LATCH``; met obliquely it slides round the other with the tip pressed only
    1.2–2 nm deeper (45°–76° from head-on), ``push.slide_drop`` in windows of
    ``SLIDE_LATCHES`` × ``LATCH`` samples.

    **The target may lie short of the touch.** A relative target is as good as the estimate
    it is resolved from (bench pyramid seeds 21 and 39: 147 and 192 nm short, the radii and
    a neighbour's x off by 20–40 nm each), so a push not touching at its target goes on
    seeking the touch, up to ``push.overtravel`` of the target's σ
    (``target_spread.target_sigma``) past it, at most ``push.overtravel_limit``. Reaching
    that bound untouched it stops there, the scene estimate slides the sphere along the
    estimated spheres it meets, and the task's outcome is ``untouched``
    (``notes["push_untouched"]`` says how far it went). An absolute target is a point of the
    sample: the push stops there.

    **The seek is slow.** Towards a relative target, the first window whose followed centre
    is within ``push.seek`` of the target's σ of it (or past it) fires ``seek``, once: the
    leaf ``seek`` asks the operator on the screen to push slowly, and its ``pushed`` is this
    same check, carried on the task's context (``carried``), its windows and rolling levels
    going on (bench pyramid --seed 1's 100034: a 0.61 nm step of a 61° oblique touch, felt
    over ≈ 0.2 s, at 0.5 µm/s only after ≈ 190 nm of slide).
    Noted: ``push_distance`` (m, the displacement from the estimate at the start),
    ``push_touched`` (bool), ``push_past_target`` (m, how far past the target it ended).
    """
    task, scene = run.task, run.scene
    carried = task.carried.get("pushed")
    if spec.name == "seek" and carried is not None:
        return carried
    sphere = task.task.sphere
    radius = scene.radius(sphere)
    height = task.notes.get("tip_height_I", run.config.alignment.h0)
    below = radius - height
    start_x = scene.centre(sphere)[0]
    measurements.resolve_again(run, "pushing to")
    config = run.config.push
    goal = task.target[0] + config.overshoot
    relative = bool(references(task.task.target))
    origin = task.frames["I"][0]
    touching = task.free_amplitude["I"] - run.config.alignment.detect_drop
    sigma = measurements.beyond_sigma(radius, scene.radius_sigma(sphere), height, 0.0)
    window = [0.0, 0.0, 0]
    """Sums of the centre estimates and amplitudes in the current window, their count."""
    follow = {"first": math.nan, "level": math.nan, "levels": 0, "low": 0}
    slide = {"first": math.nan, "level": math.nan, "levels": 0, "low": 0, "sum": 0.0, "n": 0}
    bound = [math.nan, math.inf]
    """The x (m) where the push stops untouched, and where it fires ``seek`` (inf: never, or
    fired): resolved at the first window (the target's σ aged to then), once."""

    def check(reading: Reading, sig: Signals) -> str | None:
        amplitude = sig.amplitude
        if amplitude > touching:
            return None
        reach = radius + measurements.gap(task, "I", amplitude)
        ahead = math.sqrt(max(reach * reach - below * below, 0.0))
        window[0] += origin - reading.nanostage[0] + ahead
        window[1] += amplitude
        window[2] += 1
        if window[2] < LATCH:
            return None
        centre, mean = window[0] / window[2], window[1] / window[2]
        window[0], window[1], window[2] = 0.0, 0.0, 0
        if follow["first"] != follow["first"]:
            follow["first"] = slide["first"] = centre
            if relative:
                spread = target_sigma(task.task, scene, sig.t)
                bound[0] = goal + min(config.overtravel * spread, config.overtravel_limit)
                bound[1] = task.target[0] - config.seek * spread
            else:
                bound[0] = goal
        touched = _felt(follow, centre, mean, config.touch_drop) or _slid(
            slide, centre, mean, config.slide_drop)
        if not touched and centre < bound[0]:
            if centre < bound[1]:
                return None
            bound[1] = math.inf
            return "seek"
        task.notes["push_distance"] = float(centre - start_x)
        task.notes["push_touched"] = touched
        task.notes["push_past_target"] = float(centre - task.target[0])
        if not touched and bound[0] > goal:
            task.notes["push_untouched"] = (
                f"no touch felt {(bound[0] - task.target[0]) * 1e9:.0f} nm past the target "
                f"({config.overtravel:g} σ of it, at most "
                f"{config.overtravel_limit * 1e9:.0f} nm)")
        measurements.pushed(run, start_x, centre, sig.t, sigma, touched=touched)
        return "pushed"

    task.carried["pushed"] = check
    return check


def _felt(follow: dict, centre: float, mean: float, drop: float) -> bool:
    """One window (its followed ``centre``, m, and ``mean`` amplitude, m) into the rolling
    level of ``follow``; True once ``TOUCH_WINDOWS`` windows fell ``drop`` (m) below it with
    none back within half of ``drop`` of it in between. A window between the two neither
    counts nor moves the level: the amplitude falls over a few windows as the sphere meets
    another (bench pyramid seed 29: 80.3 → 79.2, 78.6, 78.3, 77.3, 76.1 nm), and a level
    following that fall would never see it."""
    if centre - follow["first"] < ROLLING:
        return False
    level = follow["level"]
    if follow["levels"] >= LEVEL_WINDOWS and mean < level - 0.5 * drop:
        if mean < level - drop:
            follow["low"] += 1
        return follow["low"] >= TOUCH_WINDOWS
    follow["low"] = 0
    follow["level"] = mean if level != level else level + LEVEL_GAIN * (mean - level)
    follow["levels"] += 1
    return False


def _slid(slide: dict, centre: float, mean: float, drop: float) -> bool:
    """One window of ``LATCH`` samples into the long windows of ``slide`` (``SLIDE_LATCHES``
    of them make one, its mean into ``_felt`` with ``drop``, m): the oblique touch."""
    slide["sum"] += mean
    slide["n"] += 1
    if slide["n"] < SLIDE_LATCHES:
        return False
    long_mean = slide["sum"] / slide["n"]
    slide["sum"], slide["n"] = 0.0, 0
    return _felt(slide, centre, long_mean, drop)
