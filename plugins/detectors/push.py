"""Detector ``pushed`` of the push task (``dualtip.plugins.phases.push``)."""

from __future__ import annotations

import math

from dualtip.supervisor.estimation.layout import sphere_start
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import NAN, Signals

__all__ = ["LATCH", "pushed"]

LATCH = 10
"""Samples averaged for the sphere's starting centre (2 nm amplitude noise → < 1 nm)."""


def pushed(spec: LeafSpec, run: RunContext):
    """Fires ``pushed`` when the sphere has rolled the task's x displacement (+ overshoot).

    The tapping amplitude is the gap ``A`` between the tip and the sphere, so while the tip
    is near it the sphere's centre lies ``√((R + A)² − (R − h)²)`` ahead of the tip along
    x (``R`` the scene's radius, ``h`` the tip's measured height above the substrate); the
    tip is on the grasp line, so the lateral offset is left out. The centre is latched
    (mean of ``LATCH`` samples) at the first contact of the leaf; the displacement since
    then must reach ``target_x − start_x`` plus ``push.overshoot``. Noted: ``push_distance``
    (m, the displacement measured when it fired).
    """
    task = run.task
    radius = run.scene.radius(task.task.sphere)
    below = radius - task.notes.get("tip_height_I", run.config.alignment.h0)
    goal = task.task.target[0] - sphere_start(run)[0] + run.config.push.overshoot
    touching = task.free_amplitude["I"] - run.config.alignment.detect_drop
    latch = [0.0, 0, NAN]
    """Sum of centre estimates, their count, the latched start (m, tip frame)."""

    def check(reading: Reading, sig: Signals) -> str | None:
        amplitude = sig.amplitude
        if amplitude > touching:
            return None
        reach = radius + amplitude
        centre = sig.tip_x + sig.approach * math.sqrt(max(reach * reach - below * below, 0.0))
        if latch[2] != latch[2]:
            latch[0] += centre
            latch[1] += 1
            if latch[1] >= LATCH:
                latch[2] = latch[0] / latch[1]
            return None
        travelled = sig.approach * (centre - latch[2])
        if travelled < goal:
            return None
        task.notes["push_distance"] = float(travelled)
        return "pushed"

    return check
