"""Detector ``pushed`` of the push task (``dualtip.plugins.phases.push``)."""

from __future__ import annotations

import math

from dualtip.supervisor.estimation import measurements
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["LATCH", "pushed"]

LATCH = 10
"""Samples averaged per centre estimate (2 nm amplitude noise → < 1 nm)."""


def pushed(spec: LeafSpec, run: RunContext):
    """Fires ``pushed`` when the sphere's centre, followed from the amplitude, reaches the
    task's target in x plus ``push.overshoot``.

    Everything comes from the scene estimate. A target relative to other spheres is resolved
    again here: where the sphere's line, just measured by Tip I's alignment, meets them. The
    amplitude gives the gap ``g`` between the tip and the sphere (``measurements.gap``, through
    Tip I's identified amplitude curve: a tapping tip nudges the sphere ahead of it, keeping
    about the residual amplitude's gap),
    so the centre lies ``√((R + g)² − (R − h)²)`` ahead of the tip along x (``R`` the
    estimated radius, ``h`` the tip's measured height above the substrate; the tip is on
    the grasp line). Tip I is at ``−nanostage`` plus its frame's origin, measured at its
    alignment. The mean of ``LATCH`` successive estimates is compared with the goal; then
    the scene estimate puts the sphere there (``measurements.pushed``). Noted:
    ``push_distance`` (m, the displacement from the estimate at the start).
    """
    task, scene = run.task, run.scene
    sphere = task.task.sphere
    radius = scene.radius(sphere)
    height = task.notes.get("tip_height_I", run.config.alignment.h0)
    below = radius - height
    start_x = scene.centre(sphere)[0]
    measurements.resolve_again(run, "pushing to")
    goal = task.target[0] + run.config.push.overshoot
    origin = task.frames["I"][0]
    touching = task.free_amplitude["I"] - run.config.alignment.detect_drop
    sigma = measurements.beyond_sigma(radius, scene.radius_sigma(sphere), height, 0.0)
    window = [0.0, 0]
    """Sum of the centre estimates in the current window, their count."""

    def check(reading: Reading, sig: Signals) -> str | None:
        amplitude = sig.amplitude
        if amplitude > touching:
            return None
        reach = radius + measurements.gap(task, "I", amplitude)
        ahead = math.sqrt(max(reach * reach - below * below, 0.0))
        window[0] += origin - reading.nanostage[0] + ahead
        window[1] += 1
        if window[1] < LATCH:
            return None
        centre = window[0] / window[1]
        window[0], window[1] = 0.0, 0
        if centre < goal:
            return None
        task.notes["push_distance"] = float(centre - start_x)
        measurements.pushed(run, start_x, centre, sig.t, sigma)
        return "pushed"

    return check
