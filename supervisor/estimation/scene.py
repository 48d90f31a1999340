"""The scene estimate (SPEC §7): where the supervisor believes each sphere is, how well it
knows it, and from what.

Per sphere a centre (x, y, z; sample frame, m) and a radius (m), each figure with its
standard deviation σ (m) and its *source*: ``map`` (the protocol's scene, σ from the rig's
``scene_estimate``), ``microscope`` (an optical estimate, for a rig whose console reports
one), ``alignment`` (a tip's contact points and full contact, and the grasp that follows),
``placement`` (where the supervisor set it down), ``push`` (where a push left it), ``survey``
(a tip lowered onto its top). Only
measurements change it (``dualtip.supervisor.estimation.measurements`` turns readings into
figures); every plan is computed from it.

A position figure ages: the sample drifts against the tips as a random walk of
``drift`` (m/√s), so its variance grows by ``drift²·(t − t_measured)``; a radius does not.

A grasped sphere is *carried*: its centre is the grasp estimate moved by
``−(nanostage − nanostage at pick-up)`` (the nanostage moves the sample under the tips,
which hold the sphere: in the sample frame the sphere moves the other way).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["SOURCES", "Figure", "SceneEstimate", "SphereEstimate"]

SOURCES = ("map", "microscope", "alignment", "placement", "push", "survey")
AXES = ("x", "y", "z")


@dataclass(slots=True)
class Figure:
    """One estimated length: ``value`` (m), its σ (m) when measured at ``t`` (s), ``source``."""

    value: float
    sigma: float
    source: str
    t: float = 0.0

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"unknown source {self.source!r}; one of {', '.join(SOURCES)}")


@dataclass(slots=True)
class SphereEstimate:
    """One sphere: its centre figures (x, y, z), its radius, and, while it is carried, the
    nanostage readback at pick-up (m)."""

    centre: list[Figure]
    radius: Figure
    pickup: tuple[float, float, float] | None = None


@dataclass(slots=True)
class SceneEstimate:
    """Every sphere's estimate by id; ``drift`` the sample's random walk (m/√s)."""

    spheres: dict[str, SphereEstimate]
    drift: float = 0.0
    history: list[tuple[float, str, str]] = field(default_factory=list)
    """(t s, sphere id, source) of every update, in order."""

    @classmethod
    def from_map(cls, scene, config) -> SceneEstimate:
        """Seeded from the protocol's ``scene`` (a sphere without z rests on the substrate)
        with the rig's ``scene_estimate`` σ (``config``) and drift."""
        spheres = {}
        for spec in scene.spheres:
            x, y, *rest = spec.position
            z = rest[0] if rest else spec.radius
            # On the substrate a sphere's height is its radius: z is as uncertain as r.
            z_sigma = config.map_sigma if rest else config.map_radius_sigma
            spheres[spec.id] = SphereEstimate(
                centre=[Figure(x, config.map_sigma, "map"), Figure(y, config.map_sigma, "map"),
                        Figure(z, z_sigma, "map")],
                radius=Figure(spec.radius, config.map_radius_sigma, "map"))
        return cls(spheres, config.drift)

    # -- queries ----------------------------------------------------------------------------

    def radius(self, sphere: str) -> float:
        return self.spheres[sphere].radius.value

    def radius_sigma(self, sphere: str) -> float:
        return self.spheres[sphere].radius.sigma

    def carried(self, sphere: str) -> bool:
        return self.spheres[sphere].pickup is not None

    def centre(self, sphere: str, stage=None) -> tuple[float, float, float]:
        """Estimated centre (m); a carried sphere needs the nanostage readback ``stage``."""
        estimate = self.spheres[sphere]
        x, y, z = (f.value for f in estimate.centre)
        if estimate.pickup is None:
            return x, y, z
        if stage is None:
            raise ValueError(f"sphere {sphere!r} is carried: its centre needs the nanostage")
        p = estimate.pickup
        return x - (stage[0] - p[0]), y - (stage[1] - p[1]), z - (stage[2] - p[2])

    def sigma(self, sphere: str, t: float) -> tuple[float, float, float]:
        """σ (m) of the centre's x, y, z at time ``t`` (s), aged by the drift."""
        rate = self.drift * self.drift
        return tuple(math.sqrt(f.sigma * f.sigma + rate * max(t - f.t, 0.0))
                     for f in self.spheres[sphere].centre)

    def horizontal_sigma(self, sphere: str, t: float) -> float:
        """The larger of the x and y σ (m) at ``t``: the x–y uncertainty to plan a margin by."""
        sx, sy, _ = self.sigma(sphere, t)
        return max(sx, sy)

    def resting(self, exclude: str | None = None) -> dict[str, tuple]:
        """``id → ((x, y, z), radius)`` of every sphere not carried (and not ``exclude``)."""
        return {name: (self.centre(name), s.radius.value) for name, s in self.spheres.items()
                if s.pickup is None and name != exclude}

    def sources(self, sphere: str) -> dict[str, str]:
        estimate = self.spheres[sphere]
        return {**{axis: f.source for axis, f in zip(AXES, estimate.centre, strict=True)},
                "radius": estimate.radius.source}

    # -- updates ----------------------------------------------------------------------------

    def measure(self, sphere: str, t: float, source: str, **figures: tuple[float, float]) -> None:
        """Fuse measurements of a sphere that has not moved: each of ``x``, ``y``, ``z``,
        ``radius`` given as ``(value, σ)`` (m) is combined with the current figure (aged to
        ``t``) by inverse variance."""
        estimate = self.spheres[sphere]
        aged = self.sigma(sphere, t)
        for name, (value, sigma) in figures.items():
            if name == "radius":
                old, old_sigma = estimate.radius, estimate.radius.sigma
            else:
                axis = AXES.index(name)
                old, old_sigma = estimate.centre[axis], aged[axis]
            fused = _fuse(old.value, old_sigma, value, sigma)
            new = Figure(fused[0], fused[1], source, t)
            if name == "radius":
                estimate.radius = new
            else:
                estimate.centre[axis] = new
        self.history.append((t, sphere, source))

    def refit_radius(self, sphere: str, t: float, source: str, radius: float,
                     sigma: float) -> None:
        """The radius is ``radius ± sigma`` (m): the posterior of a fit that took the current
        figure as its prior, so it replaces the figure (fusing it again would count the prior
        twice: the value pulled to it twice, the σ understated by up to √2)."""
        self.spheres[sphere].radius = Figure(radius, sigma, source, t)
        self.history.append((t, sphere, source))

    def move(self, sphere: str, t: float, source: str, **figures: tuple[float, float]) -> None:
        """The sphere moved: each of ``x``, ``y``, ``z`` given as ``(value, σ)`` (m) replaces
        its figure (what was known of the old position is void); it is no longer carried."""
        estimate = self.spheres[sphere]
        for name, (value, sigma) in figures.items():
            estimate.centre[AXES.index(name)] = Figure(value, sigma, source, t)
        estimate.pickup = None
        self.history.append((t, sphere, source))

    def on_substrate(self, sphere: str, t: float, source: str) -> None:
        """The sphere is known to rest on the substrate: its centre's z is its radius."""
        estimate = self.spheres[sphere]
        radius = estimate.radius
        estimate.centre[2] = Figure(radius.value, radius.sigma, source, t)

    def pick(self, sphere: str, stage) -> None:
        """The sphere is grasped with the nanostage at ``stage`` (m): carried from now on."""
        self.spheres[sphere].pickup = (stage[0], stage[1], stage[2])

    def put(self, sphere: str, stage, t: float, source: str, z: tuple[float, float] | None = None,
            extra_sigma: float = 0.0) -> None:
        """A carried sphere left the tips with the nanostage at ``stage`` (m): it stays at its
        carried estimate (x–y σ of the grasp, aged, plus ``extra_sigma``), at height ``z``
        (``(value, σ)``, m) when given."""
        x, y, cz = self.centre(sphere, stage)
        sx, sy, sz = self.sigma(sphere, t)
        figures = {"x": (x, math.hypot(sx, extra_sigma)), "y": (y, math.hypot(sy, extra_sigma)),
                   "z": z if z is not None else (cz, sz)}
        self.move(sphere, t, source, **figures)

    def report(self, sphere: str, t: float, stage=None) -> dict:
        """The estimate of ``sphere`` at ``t`` for the run summary: centre (carried: with the
        nanostage readback ``stage``; None without one) and σ (m), radius and σ (m), the
        source of each figure."""
        estimate = self.spheres[sphere]
        known = estimate.pickup is None or stage is not None
        return {"centre_m": list(self.centre(sphere, stage)) if known else None,
                "sigma_m": list(self.sigma(sphere, t)),
                "radius_m": estimate.radius.value, "radius_sigma_m": estimate.radius.sigma,
                "source": self.sources(sphere)}


def _fuse(a: float, sa: float, b: float, sb: float) -> tuple[float, float]:
    """Inverse-variance mean of ``a ± sa`` and ``b ± sb`` and its σ (a zero σ wins)."""
    if sb == 0.0 or sa == math.inf:
        return b, sb
    if sa == 0.0:
        return a, sa
    wa, wb = 1.0 / (sa * sa), 1.0 / (sb * sb)
    return (wa * a + wb * b) / (wa + wb), 1.0 / math.sqrt(wa + wb)
