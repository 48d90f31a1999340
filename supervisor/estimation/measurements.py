"""Measurements that update the scene estimate: alignment, grasp, placement, loss, push.

Called by the detectors and automations that observe them (``dualtip.plugins.detectors``,
``dualtip.plugins.automations``), with what the supervisor itself measures: the closed-loop
stages' readbacks, the piezotube commands it sent, the tips' amplitudes, and the rig's
calibrated ``scene_estimate.registration``. Never the simulator's internals.

Frames (m). The *sample frame* is the protocol's: the substrate's plane, spheres fixed in it
while nothing touches them. Tip I rides on the motorized stage; the nanostage moves the
sample under both tips, so Tip I is at ``motorized − nanostage + registration`` in the
sample frame (sample drift aside: the scene estimate ages for it). The guide records Tip I's
contact points in its own frame ``−nanostage`` (``guide``), whose origin in the sample frame
is ``motorized + registration``. Tip II rides on the manual stage (no readback) plus the
open-loop piezotube: its frame is the piezotube command, whose origin in the sample frame is
unknown until Tip II touches a sphere whose centre the scene knows (Tip I's alignment just
measured it): then ``origin = centre + ρ − command`` (Tip II touches from +x).

An amplitude is read as the gap to the surface (``gap``) through the tip's amplitude curve,
identified from its approach onto the substrate (``task.amplitude_curves``,
``dualtip.supervisor.estimation.amplitude``), as the guide's estimators read it; a tip at
height ``h`` above the substrate with gap ``g`` to a sphere of radius ``R`` resting on it is
``ρ = √((R + g)² − (R − h)²)`` from its centre's vertical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dualtip.supervisor.estimation.layout import settled, slide
from dualtip.supervisor.estimation.sphere_size import SphereSize, sphere_size
from dualtip.supervisor.estimation.targets import TargetError, references, resolve
from dualtip.supervisor.tick.context import RunContext

__all__ = ["GAP_SIGMA", "LINE_SIGMA", "RELEASE_SIGMA", "SLID", "SUPPORT_MARGIN", "Contact",
           "aligned", "beyond_sigma", "contact_gaps", "contact_inputs", "gap", "gripped",
           "horizontal", "lost", "placed", "pushed", "radius_inputs", "resolve_again", "surveyed",
           "tip_I_origin"]

GAP_SIGMA = 10e-9
"""m: σ of a gap read from an averaged amplitude near contact (the identified curve's error,
≈ 3 nm, plus the amplitude's drift between the approach and the contact)."""
LINE_SIGMA = 5e-9
"""m: least σ of a sphere's y from a guide fit (taps nudge the sphere; the tip drifts)."""
SLID = 1e-9
"""m: a pushed sphere's sideways slide beyond which it is placed by the spheres it met."""
SUPPORT_MARGIN = 50e-9
"""m: a sphere this close to a placed one's surface supports it (its σ counts)."""
RELEASE_SIGMA = 20e-9
"""m: how far the parting tips may roll a released sphere (their squeeze lets go)."""


@dataclass(frozen=True, slots=True)
class Contact:
    """A tip at full contact on the grasp line: its position in its own frame (x, y; m), its
    amplitude (m) and the time (s), each averaged over the steady samples."""

    x: float
    y: float
    amplitude: float
    t: float


def gap(task, tip: str, amplitude: float) -> float:
    """The tip–surface gap (m) read from a tapping amplitude (m) of Tip ``tip`` through the
    curve its approach identified (``task.amplitude_curves[tip]``). Without one (an adapter
    whose tips never approached the substrate) the amplitude itself is taken as the gap."""
    curve = task.amplitude_curves.get(tip)
    return amplitude if curve is None else curve.gap(amplitude)


def horizontal(radius: float, height: float, gap_m: float = 0.0) -> float:
    """``ρ`` (m): how far from a resting sphere's vertical axis a tip at ``height`` above its
    bottom sits at gap ``gap_m``; ``∂ρ/∂R`` follows as ``(gap + height)/ρ``."""
    reach, below = radius + gap_m, radius - height
    return math.sqrt(max(reach * reach - below * below, 0.0))


def beyond_sigma(radius: float, radius_sigma: float, height: float, gap_m: float) -> float:
    """σ (m) of a centre placed ``horizontal(radius, height, gap_m)`` beyond a tip: from the
    radius's σ and ``GAP_SIGMA``."""
    rho = max(horizontal(radius, height, gap_m), 1e-12)
    return math.hypot((gap_m + height) / rho * radius_sigma, (radius + gap_m) / rho * GAP_SIGMA)


def tip_I_origin(run: RunContext, motorized) -> tuple[float, float]:
    """Sample-frame origin (x, y; m) of Tip I's frame ``−nanostage``: the motorized readback
    (averaged: it reads to ≈ 12 nm per sample) plus the registration."""
    registration = run.config.scene_estimate.registration
    return motorized[0] + registration[0], motorized[1] + registration[1]


def _height(run: RunContext, tip: str) -> float:
    return run.task.notes.get(f"tip_height_{tip}", run.config.alignment.h0)


def radius_inputs(run: RunContext) -> tuple:
    """The arguments of ``sphere_size`` for the task's sphere from Tip I's contact points
    (its guide fit's): the points, their gaps, Tip I's height and the scene's radius and σ."""
    points, amplitudes, curve, height, radius, sigma = contact_inputs(run)
    return points, contact_gaps(curve, amplitudes), height, radius, sigma


def contact_inputs(run: RunContext) -> tuple:
    """What `radius_inputs` reads, before the gaps: Tip I's contact points, their
    amplitudes (m), its amplitude curve (None without one), its height and the scene's
    radius and σ. ``full_contact`` submits these to the run's offload on its leaf's entry
    and the job reads the gaps (`contact_gaps`: twelve table look-ups, ≈ 60–100 µs on a
    cold entry's tick) with the fit (≈ 3–4 ms)."""
    task, scene = run.task, run.scene
    sphere = task.task.sphere
    points, amplitudes = task.contact_points["I"]
    return (points, amplitudes, task.amplitude_curves.get("I"), _height(run, "I"),
            scene.radius(sphere), scene.radius_sigma(sphere))


def contact_gaps(curve, amplitudes) -> list[float]:
    """The gaps (m) contact ``amplitudes`` (m) mean through ``curve`` (an
    ``AmplitudeCurve``; None: the amplitude is the gap, as `gap`)."""
    return [a if curve is None else curve.gap(a) for a in amplitudes]


def _radius(run: RunContext, t: float, size: SphereSize | None) -> None:
    """The radius Tip I's contact points give (``size``, computed here from `radius_inputs`
    if None: ``sphere_size`` against the scene's radius as its prior, so its posterior
    replaces the scene's figure); the sphere rests on the substrate (an alignment at ``h0``
    above it says so): z is its radius."""
    scene, sphere = run.scene, run.task.task.sphere
    if size is None:
        size = sphere_size(*radius_inputs(run))
    scene.refit_radius(sphere, t, "alignment", size.radius, size.radius_sigma)
    scene.on_substrate(sphere, t, "alignment")


def aligned(run: RunContext, tip: str, contact: Contact, motorized,
            size: SphereSize | None = None) -> None:
    """A tip reached full contact: what its alignment measured of the task's sphere.

    Tip I: the radius from its contact points (read on the closed-loop nanostage; Tip II's
    are commands to the open-loop piezotube, whose residual hysteresis and creep bend the
    contour the radius is read from), the centre's y from the grasp line (the guide's fit,
    in the sample frame), its x from the contact plus ``ρ``; fused with what the scene knew.
    Tip II: its frame is registered to the sample by the centre just measured
    (``task.frames["II"]``). ``motorized``: the motorized readback (x, y; m)
    averaged while Tip I aligned (it stays put). Needs the tip's guide fit. ``size``: Tip
    I's ``sphere_size`` of its contact points (`radius_inputs`), if already computed.
    """
    task, scene = run.task, run.scene
    sphere = task.task.sphere
    task.contacts[tip] = contact
    if tip == "I":
        _radius(run, contact.t, size)
    radius, radius_sigma = scene.radius(sphere), scene.radius_sigma(sphere)
    height = _height(run, tip)
    g = gap(task, tip, contact.amplitude)
    rho = horizontal(radius, height, g)
    x_sigma = beyond_sigma(radius, radius_sigma, height, g)
    fit = task.fits[tip]
    if tip == "I":
        ox, oy = tip_I_origin(run, motorized)
        task.frames["I"] = (ox, oy)
        scene.measure(sphere, contact.t, "alignment",
                      x=(contact.x + ox + rho, x_sigma),
                      y=(fit.y0 + oy, math.hypot(fit.y0_std, LINE_SIGMA)))
        return
    cx, cy, _ = scene.centre(sphere)
    task.frames["II"] = (cx + rho - contact.x, cy - fit.y0)


def gripped(run: RunContext, stage, motorized, piezotube: float, t: float) -> None:
    """The grip is recorded (nanostage and motorized readbacks ``stage``, ``motorized``,
    Tip II's piezotube x as sent; m): the sphere is carried from here.

    Squeezed between the tips it centres between them: its x is the tips' midpoint plus
    half the difference of their ``ρ`` at contact (each tip sits at its own height). Tip I
    is at ``−nanostage`` plus its frame's origin (measured at its alignment, else from
    ``motorized``), Tip II at its command plus its registered origin. Without Tip II's
    registration the centre is ``ρ`` beyond Tip I.
    """
    task, scene = run.task, run.scene
    sphere = task.task.sphere
    radius = scene.radius(sphere)
    origin = task.frames.get("I") or tip_I_origin(run, motorized)
    tip_I = origin[0] - stage[0]
    rho_I = horizontal(radius, _height(run, "I"))
    x = tip_I + rho_I
    if "II" in task.frames:
        tip_II = piezotube + task.frames["II"][0]
        x = 0.5 * (tip_I + tip_II) + 0.5 * (rho_I - horizontal(radius, _height(run, "II")))
        task.notes["tip_offset_II"] = tip_II - x
    task.notes["tip_offset_I"] = x - tip_I
    sx, _, _ = scene.sigma(sphere, t)
    scene.move(sphere, t, "alignment", x=(x, sx))
    resolve_again(run, "placing at")
    scene.pick(sphere, stage)


def resolve_again(run: RunContext, doing: str) -> None:
    """Resolve the task's target again from the scene estimate, if it is relative to other
    spheres: once its own alignment has measured the sphere (its radius; for a push, the
    line it rolls along), where it is to go moves with it (a sphere 0.2 µm larger than the
    map says would otherwise be set down 0.2 µm into the sphere it is to touch). Should the
    measured sphere leave no such point, the target resolved at the start is kept, and
    ``notes["target_kept"]`` says why (``doing``: "placing at", "pushing to")."""
    task = run.task
    if not references(task.task.target):
        return
    try:
        task.target = resolve(task.task, run.scene.resting())
    except TargetError as error:
        task.notes["target_kept"] = f"{error}: {doing} the target resolved at the start"


def placed(run: RunContext, stage, t: float) -> None:
    """The carried sphere is set down (nanostage ``stage``, m): it stays where it was carried
    to, on the substrate; for ``place_on: spheres`` it comes to rest on the estimated spheres
    under it (``layout.settled``: in their pocket when it is let go over one), as uncertain
    as they are. Its x–y σ grows by ``RELEASE_SIGMA``."""
    task, scene = run.task, run.scene
    sphere = task.task.sphere
    radius, radius_sigma = scene.radius(sphere), scene.radius_sigma(sphere)
    if getattr(task.task, "place_on", "substrate") != "spheres":
        scene.put(sphere, stage, t, "placement", z=(radius, radius_sigma),
                  extra_sigma=RELEASE_SIGMA)
        return
    x, y, _ = scene.centre(sphere, stage)
    others = scene.resting(exclude=sphere)
    rest = settled(x, y, radius, list(others.values()))
    spread = max((max(scene.sigma(name, t)) for name, (centre, other) in others.items()
                  if math.dist(rest, centre) < radius + other + SUPPORT_MARGIN), default=0.0)
    sx, sy, _ = scene.sigma(sphere, t)
    scene.move(sphere, t, "placement", x=(rest[0], math.hypot(sx, spread, RELEASE_SIGMA)),
               y=(rest[1], math.hypot(sy, spread, RELEASE_SIGMA)),
               z=(rest[2], math.hypot(radius_sigma, spread)))


def lost(run: RunContext, stage, t: float) -> None:
    """The carried sphere slipped out (nanostage ``stage``, m): it fell near where it was
    carried to, within about its radius."""
    sphere = run.task.task.sphere
    scene = run.scene
    scene.put(sphere, stage, t, "alignment", extra_sigma=scene.radius(sphere))


def pushed(run: RunContext, start_x: float, x: float, t: float, x_sigma: float,
           touched: bool = False) -> None:
    """A push took the task's sphere from its estimated centre (x ``start_x``, on the y its
    alignment measured) until its centre, followed from the amplitude, read ``x ± x_sigma``
    (m). ``touched``: the tip felt it meet a sphere there, so it is there, on its line;
    otherwise it slid along the estimated spheres it met (``layout.slide``), and where it
    slid sideways their σ adds to its own."""
    scene = run.scene
    sphere = run.task.task.sphere
    _, y, z = scene.centre(sphere)
    _, sy, sz = scene.sigma(sphere, t)
    if touched:
        scene.move(sphere, t, "push", x=(x, x_sigma), y=(y, sy), z=(z, sz))
        return
    others = scene.resting(exclude=sphere)
    radius = scene.radius(sphere)
    px, py = slide(start_x, y, z, radius, x, others.values())
    met = max((scene.horizontal_sigma(name, t) for name, (centre, other) in others.items()
               if math.dist((px, py, z), centre) < radius + other + SLID), default=0.0)
    if abs(py - y) > SLID:
        x_sigma, sy = math.hypot(x_sigma, met), math.hypot(sy, met)
    scene.move(sphere, t, "push", x=(px, x_sigma), y=(py, sy), z=(z, sz))


def surveyed(run: RunContext, sphere: str, top: float, t: float) -> None:
    """Tip I read the top of ``sphere``, resting on the substrate, ``top`` (m) above the
    substrate (the survey: the motorized readback less the substrate's touch less the gap
    its amplitude reads). Its radius and its centre's height are ``top/2``, each ``± σ/2``
    with σ the two gaps' (the top's, the substrate touch's: ``GAP_SIGMA`` each), fused
    with what the scene knew (the alignment's fit of one contour: an independent reading).
    Noted as ``survey_<sphere>`` (the top, m)."""
    half, sigma = 0.5 * top, math.sqrt(0.5) * GAP_SIGMA
    run.task.notes[f"survey_{sphere}"] = top
    run.scene.measure(sphere, t, "survey", radius=(half, sigma), z=(half, sigma))
