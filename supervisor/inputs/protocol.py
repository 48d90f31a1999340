"""Assembly protocols: YAML documents validated into pydantic models.

A protocol names the rig and simulation configuration (paths relative to the protocol
file, with inline overrides), the scene the simulated rig starts from, the plugins to load,
and the tasks to perform in order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from dualtip.supervisor.inputs.rig_config import Model, OverridesAt, RigConfig, load_model
from dualtip.supervisor.inputs.units import Angle, Length, Stiffness
from dualtip.supervisor.inputs.yaml_lines import InputError, InputErrors, load_yaml, locate
from pydantic import Discriminator, Field, Tag, field_validator, model_validator

__all__ = [
    "MAX_SPHERES",
    "RADIUS_RANGE",
    "Loaded",
    "PickPlace",
    "Pocket",
    "Protocol",
    "Push",
    "Scene",
    "SphereSpec",
    "Target",
    "Touching",
    "is_file",
    "load_protocol",
    "read_protocol",
]

XY = tuple[Length, Length]
MAX_SPHERES = 50
"""Most spheres in a scene: an assembly is a handful; checks and the simulator grow with
the square of the count."""
RADIUS_RANGE = (0.1e-6, 50e-6)
"""Radii (m) a dual-tip AFM gripper handles: a microsphere (SPEC §1: 2–3 µm)."""


class Touching(Model):
    """A target beside other spheres, on the substrate, their surfaces ``gap`` apart.

    Placed: touching one sphere, the centre at ``angle`` from +x in the x–y plane; or
    touching two, at the one of the two such points nearer to where the sphere is when the
    task starts. Pushed (a push moves its sphere along +x on its own line): where that line
    first brings it into touch with the sphere, or the first of the two it meets.
    """

    touching: str | list[str] = Field(description="the sphere id, or two ids")
    angle: Angle | None = Field(None, description="direction from the one sphere, rad "
                                "(written with its unit: 240 deg); placing beside one only")
    gap: Length = Field(0.0, ge=0, description="space left between the surfaces, m")

    @property
    def spheres(self) -> tuple[str, ...]:
        return (self.touching,) if isinstance(self.touching, str) else tuple(self.touching)

    @model_validator(mode="after")
    def _one_or_two(self) -> Touching:
        count = len(self.spheres)
        if count not in (1, 2):
            raise ValueError(f"touching names one sphere or two; got {count}")
        if count == 2 and self.angle is not None:
            raise ValueError("touching two spheres takes no angle: the point is fixed by both")
        return self


class Pocket(Model):
    """A target resting on three spheres: where a sphere of this one's radius touches all
    three, from above."""

    pocket: list[str] = Field(description="the three sphere ids")

    @property
    def spheres(self) -> tuple[str, ...]:
        return tuple(self.pocket)

    @model_validator(mode="after")
    def _three(self) -> Pocket:
        if len(self.pocket) != 3:
            raise ValueError(f"a pocket rests on exactly 3 spheres; got {len(self.pocket)}")
        return self


def _target_form(value: Any) -> str | None:
    if isinstance(value, Touching) or (isinstance(value, dict) and "touching" in value):
        return "target[touching]"
    if isinstance(value, Pocket) or (isinstance(value, dict) and "pocket" in value):
        return "target[pocket]"
    return None if isinstance(value, dict) else "target[xy]"


Target = Annotated[
    Annotated[XY, Tag("target[xy]")] | Annotated[Touching, Tag("target[touching]")]
    | Annotated[Pocket, Tag("target[pocket]")],
    Discriminator(_target_form, custom_error_type="target_form",
                  custom_error_message="a target is [x, y], {touching: ...} or {pocket: [...]}"),
]
"""Where a task puts its sphere: a point ``(x, y)`` of the sample frame (m), or relative to
other spheres (``Touching``, ``Pocket``), resolved from the scene estimate when the task
starts (``dualtip.supervisor.estimation.targets``)."""


class SphereSpec(Model):
    """A sphere of the scene: centre (x, y[, z]) in the sample frame, radius (m)."""

    id: str = Field(min_length=1)
    position: tuple[Length, ...] = Field(min_length=2, max_length=3,
                                         description="(x, y) on the substrate or (x, y, z), m")
    radius: Length

    @field_validator("radius")
    @classmethod
    def _microsphere(cls, radius: float) -> float:
        low, high = RADIUS_RANGE
        if not low <= radius <= high:
            raise ValueError(f"a radius of {radius:g} m is out of range: a microsphere's lies "
                             f"within {low * 1e6:g}–{high * 1e6:g} µm (a number without a "
                             "unit is in metres: write e.g. '2.5 um')")
        return radius


class Scene(Model):
    """The simulated rig's sample; ids are unique and spheres do not overlap (checked by
    ``dualtip.supervisor.inputs.validate``, which can name the offending entry)."""

    spheres: list[SphereSpec] = Field(min_length=1, max_length=MAX_SPHERES)

    def radius(self, sphere_id: str) -> float:
        return next(s.radius for s in self.spheres if s.id == sphere_id)


class TaskBase(Model):
    sphere: str = Field(min_length=1)
    target: Target
    tolerance: Length | None = Field(
        None, gt=0, description="x–y distance to the target it may end at, m (default: the "
        "rig's scene_estimate.tolerance)")
    confirm: bool = Field(False, description="wait for the operator at each phase boundary")
    estimator: str | None = Field(None, min_length=1,
                                  description="guide estimator, overrides the rig's default")
    couplings: dict[str, str] = Field(
        default_factory=dict,
        description="GROUP.LEAF.AXIS → coupling name: sets that leaf's coupling on that axis",
    )
    detectors: dict[str, list[Annotated[str, Field(min_length=1)]]] = Field(
        default_factory=dict,
        description="GROUP.LEAF → detector names: event sources added to that leaf's own",
    )


class PickPlace(TaskBase):
    """Align both tips, grasp, lift, transport, place, release.

    The assistive scheme's transport spring (Eq. 10) is the rig's ``k_z``, or the task's;
    or, with ``transport_height``, the one that holds the sphere at that height: set at the
    pull-off from the residual force measured then (``dualtip.plugins.detectors.pickplace``).
    """

    kind: Literal["pick_place"]
    feedback: Literal["feel", "assist"] = "assist"
    k_z: Stiffness | None = Field(None, gt=0, description="transport spring, overrides the rig's")
    transport_height: Length | None = Field(
        None, gt=0, description="assist: carry the sphere this high above its pick-up height "
        "(m); k_z is set at the pull-off so that Eq. 10 balances there")
    place_on: Literal["substrate", "spheres"] = "substrate"

    @model_validator(mode="after")
    def _one_transport_rule(self) -> PickPlace:
        if self.k_z is not None and self.transport_height is not None:
            raise ValueError("give k_z or transport_height, not both")
        return self


class Push(TaskBase):
    """Align Tip I and push the sphere along the substrate to its target."""

    kind: Literal["push"]


Task = Annotated[PickPlace | Push, Field(discriminator="kind")]


class Plugins(Model):
    """The protocol's ``plugins`` as a mapping: modules to ``load``, plugins to ``disable``
    (by name, as ``dualtip plugins`` lists them: ``couplings``, ``sim``, a module name)."""

    load: list[str] = Field(default_factory=list)
    disable: list[str] = Field(default_factory=list)


class Protocol(Model):
    name: str = Field(min_length=1)
    rig: str = Field("../config/rig.yaml", description="rig configuration, relative path")
    sim: str = Field("../config/sim.yaml", description="simulation configuration, relative path")
    rig_overrides: dict[str, Any] = Field(default_factory=dict)
    sim_overrides: dict[str, Any] = Field(default_factory=dict)
    seed: int = Field(0, ge=0, lt=2**64, description="seed of the simulated rig's noise")
    plugins: list[str] | Plugins = Field(
        default_factory=list, description="modules to load, or {load: [...], disable: [...]}")
    scene: Scene
    tasks: list[Task] = Field(min_length=1)

    @property
    def plugin_modules(self) -> list[str]:
        """The plugin modules this protocol loads."""
        return self.plugins if isinstance(self.plugins, list) else self.plugins.load

    @property
    def disabled_plugins(self) -> list[str]:
        """The plugins this protocol blocks."""
        return [] if isinstance(self.plugins, list) else self.plugins.disable


class Loaded(Model):
    """A protocol with its rig configuration loaded and its paths resolved."""

    model_config = Model.model_config | {"arbitrary_types_allowed": True}
    path: Path
    protocol: Protocol
    rig: RigConfig
    rig_path: Path
    sim_path: Path
    lines: dict


def is_file(path: Path) -> bool:
    """Whether ``path`` is a file; a name the system refuses (too long, a NUL) is none."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def _rig(path: Path, data: dict, lines, rig_path: str | Path | None) -> RigConfig:
    """The rig configuration the protocol's ``data`` names (or ``rig_path``), its
    ``rig_overrides`` merged; raises ``InputError`` located where each error was written."""
    written = data.get("rig", Protocol.model_fields["rig"].default)
    rig_file = Path(rig_path) if rig_path else path.parent / str(written)
    if rig_path is None and not is_file(rig_file):
        raise InputError(path, locate(("rig",), lines).line, "rig",
                         f"no such file: {rig_file}")
    return load_model(RigConfig, rig_file, data.get("rig_overrides") or None,
                      overrides_at=OverridesAt(path, lines, ("rig_overrides",)))


def read_protocol(path: str | Path, *, rig_path: str | Path | None = None,
                  sim_path: str | Path | None = None) -> tuple[Loaded, list[InputError]]:
    """Read, validate and resolve a protocol; ``rig_path``/``sim_path`` replace its own.
    Returns it with the errors of its plan (``validate.plan_errors``).

    Raises ``InputErrors`` with every schema error found in one pass: in the protocol, and
    in the rig file or its inline overrides (each located where it was written) when the
    protocol's ``rig`` and ``rig_overrides`` are readable.
    """
    from dualtip.supervisor.inputs.rig_config import validate_model
    from dualtip.supervisor.inputs.validate import plan_errors

    path = Path(path)
    data, lines = load_yaml(path)
    if not isinstance(data, dict):
        raise InputError(path, 1, "", "a protocol is a mapping with name, scene and tasks")
    errors: list[InputError] = []
    protocol = rig = None
    try:
        protocol = validate_model(Protocol, data, path, lines)
    except InputErrors as exc:
        errors.extend(exc.errors)
    readable = (isinstance(data.get("rig", ""), str)
                and isinstance(data.get("rig_overrides", {}) or {}, dict))
    if readable:
        try:
            rig = _rig(path, data, lines, rig_path)
        except InputErrors as exc:
            errors.extend(exc.errors)
        except InputError as exc:
            errors.append(exc)
    if errors:
        raise InputErrors(errors)
    sim_file = Path(sim_path) if sim_path else path.parent / protocol.sim
    loaded = Loaded(path=path, protocol=protocol, rig=rig,
                    rig_path=Path(rig_path) if rig_path else path.parent / protocol.rig,
                    sim_path=sim_file, lines=lines)
    return loaded, plan_errors(path, protocol, lines, rig)


def load_protocol(path: str | Path, *, rig_path: str | Path | None = None,
                  sim_path: str | Path | None = None) -> Loaded:
    """``read_protocol``, raising ``validate.PlanError`` for an impossible plan."""
    from dualtip.supervisor.inputs.validate import PlanError

    loaded, errors = read_protocol(path, rig_path=rig_path, sim_path=sim_path)
    if errors:
        raise PlanError(errors)
    return loaded
