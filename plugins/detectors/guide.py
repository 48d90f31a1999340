"""Detectors of tip alignment: the virtual guide (Eq. 5–7) and full contact (Eq. 3's A_CP).

Provided as ``guide`` and ``full_contact`` by ``dualtip.plugins.detectors``.
"""

from __future__ import annotations

import math
from collections import deque

from dualtip.supervisor.estimation.measurements import (
    Contact,
    aligned,
    contact_gaps,
    contact_inputs,
)
from dualtip.supervisor.estimation.sphere_fit import (
    ContactPointCollector,
    FitRefused,
    drifting_priors,
)
from dualtip.supervisor.estimation.sphere_size import sphere_size
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.offload import LATENCY, ticks_for
from dualtip.supervisor.tick.signals import APPROACH, Signals

__all__ = ["CLEARANCE", "STEADY", "contact_size", "estimator_name", "full_contact", "guide"]

CLEARANCE = 0.1e-6
"""How far behind the nearest kept contact point (m, along the approach) the tip must be
before the guide switches on."""
STEADY = 20
"""Consecutive samples (20 ms at 1 kHz) on the grasp line and at full contact before
``contact`` fires."""


def estimator_name(run: RunContext) -> str:
    """The task's guide estimator: the protocol's ``estimator``, else the rig's default."""
    return getattr(run.task.task, "estimator", None) or run.config.guide.estimator


def _collector(spec: LeafSpec, run: RunContext) -> ContactPointCollector:
    """The task's collector for the leaf's tip, created on first use from the rig's ``guide``
    parameters and the tip's free amplitude ``A0`` (measured before its descent)."""
    task, tip = run.task, spec.tip
    if tip not in task.collectors:
        guide = run.config.guide
        low, high = guide.window
        task.collectors[tip] = ContactPointCollector(
            task.free_amplitude[tip], guide.points, guide.spacing, low, high)
    return task.collectors[tip]


def guide(spec: LeafSpec, run: RunContext):
    """Offers every tick's tip position and amplitude to the tip's collector (the position
    is the nanostage readback for Tip I, the piezotube command for Tip II, which has no
    readback; both in the frame of ``tip_x``/``tip_y``); once it holds
    ``n`` points, fits the configured estimator after each newly kept point.

    The fit runs off the tick (``dualtip.supervisor.tick.offload``): submitted on the tick
    its point was kept, its outcome is used ``offload.LATENCY`` (20 ms) of rig time later —
    on exactly that tick on a virtual clock, so a seeded simulated run does not depend on
    the machine's speed; on the first tick from then on that has it on the wall clock. The
    exploration goes on meanwhile (later points submit later fits); the fits' outcomes are
    used in the order they were submitted, and once one is accepted the later ones are
    dropped. A fit's latency thus delays ``guided`` by 20 ms against a fit on the tick.

    An accepted fit stores the grasp line ``y0`` (m, the tip's frame), the fit and its points
    in the task context; ``guided`` fires once the tip is next clear of the surface (free
    amplitude, and ``CLEARANCE`` behind every kept point along its approach), so that the
    guide's spring never drags the tip across the sphere (which would push it). A refused
    fit (``FitRefused``) keeps the exploration going. ``known_radius`` is given the scene
    estimate's radius of the task's sphere (the map's, until an alignment refines it) and the
    tip's measured height (``h0`` if not measured); every estimator also gets the points'
    times, the radius's σ, the sample's drift rate (rig ``scene_estimate.drift``), the tip
    height's σ (rig ``guide.height_sigma``) and, for the piezotube, its creep (rig
    ``piezotube_model.creep``), which ``drifting`` uses (`sphere_fit.drifting_priors`).
    """
    task, tip = run.task, spec.tip
    collector = _collector(spec, run)
    name = estimator_name(run)
    fit = run.registry.get("estimators", name)
    height_sigma, creep = drifting_priors(run.config, tip,
                                          piezotube=spec.actuator == "piezotube")
    known = {
        "nominal_radius": run.scene.radius(task.task.sphere),
        "tip_height": task.notes.get(f"tip_height_{tip}", run.config.alignment.h0),
        "curve": task.amplitude_curves.get(tip),
        "radius_sigma": run.scene.radius_sigma(task.task.sphere),
        "drift_rate": run.config.scene_estimate.drift,
        "creep": creep,
        "height_sigma": height_sigma,
    }

    measured = spec.actuator == "nanostage"
    free = task.free_amplitude[tip] - run.config.alignment.detect_drop
    approach = APPROACH[tip]
    offload = run.offload
    latency = ticks_for(LATENCY, run.dt)
    front = [math.inf]
    """Smallest ``approach·x`` of the kept points, m: the contact nearest the tip's side."""
    pending: deque[list] = deque()
    """Fits submitted and not yet used: ``[ticks until due, job, points, amplitudes]``."""

    def apply(job, points, amplitudes, t: float) -> bool:
        """Use a fit's outcome on tick ``t`` (s); whether it gave the grasp line."""
        try:
            result = job.result()
        except FitRefused as refusal:
            task.notes[f"refusals_{tip}"] = task.notes.get(f"refusals_{tip}", 0) + 1
            task.notes[f"last_refusal_{tip}"] = str(refusal)
            return False
        task.grasp_line[tip] = result.y0
        task.fits[tip] = result
        task.contact_points[tip] = (points, amplitudes)
        task.notes[f"localised_at_{tip}"] = t
        front[0] = float((approach * points[:, 0]).min())
        return True

    def due(t: float) -> None:
        """Count down the pending fits; use each one due whose result is in, in order."""
        for entry in pending:
            entry[0] -= 1
        while pending and pending[0][0] <= 0:
            entry = pending[0]
            if not offload.ready(entry[1]):
                return
            pending.popleft()
            if apply(entry[1], entry[2], entry[3], t):
                pending.clear()

    def check(reading: Reading, sig: Signals) -> str | None:
        if front[0] < math.inf:
            clear = approach * sig.tip_x < front[0] - CLEARANCE and sig.amplitude > free
            return "guided" if clear else None
        if pending:
            due(sig.t)
            if front[0] < math.inf:
                return None
        if measured:
            x, y = -reading.nanostage[0], -reading.nanostage[1]
        else:
            x, y = sig.tip_x, sig.tip_y
        if not collector.offer(x, y, sig.amplitude, sig.t) or not collector.ready:
            return None
        points, amplitudes = collector.points, collector.amplitudes
        job = offload.submit(fit, points, amplitudes, times=collector.times, **known)
        pending.append([latency, job, points, amplitudes])
        return None

    return check


def full_contact(spec: LeafSpec, run: RunContext):
    """Fires ``contact`` once, on the grasp line (``|y − y0| ≤ guide.on_line``), the
    amplitude stays at or below ``A_CP`` for ``STEADY`` samples. Off the line, or crossing
    it for a few ticks while the guide pulls the tip over, it does not fire: touching the
    flank is not the contact Eq. 3 latches ``x_CP`` on.

    Firing, it hands the scene estimate the contact (``measurements.aligned``): the tip's
    position in the guide's frame and its amplitude averaged over the steady samples, and
    the motorized readback averaged over the whole leaf (Tip I's stage holds still while it
    aligns).

    Tip I's radius (``sphere_size`` of its guide fit's contact points, ≈ 3–4 ms) is fitted
    off the tick, with the gaps its contact amplitudes are read as (`contact_size`):
    submitted to the run's offload on the leaf's entry (its inputs,
    ``measurements.contact_inputs``, do not change while the tip approaches) and taken at
    contact, at least ``STEADY`` ticks later. On a virtual clock it is always in by then,
    so ``contact`` fires on the tick it would with the fit on that tick; on the wall clock
    a fit not yet back holds ``contact`` until the first tick that has it.
    """
    threshold = run.task.couplings.A_CP
    offload = run.offload
    size = None
    if spec.tip == "I" and "I" in run.task.contact_points:
        size = offload.submit(contact_size, *contact_inputs(run))
    tolerance = run.config.guide.on_line
    measured = spec.actuator == "nanostage"
    steady = [0, 0.0, 0.0, 0.0]
    """Samples at contact, and the sums of the tip's x, y and amplitude over them."""
    motorized = [0, 0.0, 0.0]

    def check(reading: Reading, sig: Signals) -> str | None:
        m = reading.motorized
        motorized[0] += 1
        motorized[1] += m[0]
        motorized[2] += m[1]
        if abs(sig.tip_y - sig.grasp_line) > tolerance or sig.amplitude > threshold:
            steady[0] = 0
            steady[1] = steady[2] = steady[3] = 0.0
            return None
        if measured:
            x, y = -reading.nanostage[0], -reading.nanostage[1]
        else:
            x, y = sig.tip_x, sig.tip_y
        steady[0] += 1
        steady[1] += x
        steady[2] += y
        steady[3] += sig.amplitude
        count = steady[0]
        if count < STEADY or (size is not None and not offload.ready(size)):
            return None
        contact = Contact(steady[1] / count, steady[2] / count, steady[3] / count, sig.t)
        n = motorized[0]
        aligned(run, spec.tip, contact, (motorized[1] / n, motorized[2] / n),
                None if size is None else size.result())
        return "contact"

    return check


def contact_size(points, amplitudes, curve, tip_height: float, radius: float,
                 radius_sigma: float):
    """``sphere_size`` of Tip I's contact ``points`` with the gaps their ``amplitudes`` (m)
    mean through ``curve`` (``measurements.contact_gaps``): the offload's job, so the gaps
    are read off the entry's tick (``measurements.contact_inputs`` gives the arguments)."""
    return sphere_size(points, contact_gaps(curve, amplitudes), tip_height, radius,
                       radius_sigma)
