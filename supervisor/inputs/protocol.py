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
from dualtip.supervisor.inputs.yaml_lines import InputError, load_yaml
from pydantic import Discriminator, Field, Tag, model_validator

__all__ = [
    "Loaded",
    "PickPlace",
    "Pocket",
    "Protocol",
    "Push",
    "Scene",
    "SphereSpec",
    "Target",
    "Touching",
    "load_protocol",
]

XY = tuple[Length, Length]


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
    radius: Length = Field(gt=0)


class Scene(Model):
    """The simulated rig's sample; ids are unique and spheres do not overlap (checked by
    ``dualtip.supervisor.inputs.validate``, which can name the offending entry)."""

    spheres: list[SphereSpec] = Field(min_length=1)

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


class PickPlace(TaskBase):
    """Align both tips, grasp, lift, transport, place, release."""

    kind: Literal["pick_place"]
    feedback: Literal["feel", "assist"] = "assist"
    k_z: Stiffness | None = Field(None, gt=0, description="transport spring, overrides the rig's")
    place_on: Literal["substrate", "spheres"] = "substrate"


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
    seed: int = 0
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


def load_protocol(path: str | Path, *, rig_path: str | Path | None = None,
                  sim_path: str | Path | None = None) -> Loaded:
    """Read, validate and resolve a protocol; ``rig_path``/``sim_path`` replace its own.

    Raises ``InputError`` for a schema error (in the protocol, the rig file or an inline
    override, each located where it was written) and for an impossible plan
    (``dualtip.supervisor.inputs.validate.plan_errors``).
    """
    from dualtip.supervisor.inputs.rig_config import validate_model
    from dualtip.supervisor.inputs.validate import PlanError, plan_errors

    path = Path(path)
    data, lines = load_yaml(path)
    if not isinstance(data, dict):
        raise InputError(path, 1, "", "a protocol is a mapping with name, scene and tasks")
    protocol = validate_model(Protocol, data, path, lines)
    base = path.parent
    rig_file = Path(rig_path) if rig_path else base / protocol.rig
    sim_file = Path(sim_path) if sim_path else base / protocol.sim
    if rig_path is None and not rig_file.is_file():
        raise InputError(path, lines.get(("rig",)), "rig", f"no such file: {rig_file}")
    rig = load_model(RigConfig, rig_file, protocol.rig_overrides or None,
                     overrides_at=OverridesAt(path, lines, ("rig_overrides",)))
    errors = plan_errors(path, protocol, lines, rig)
    if errors:
        raise PlanError(errors)
    return Loaded(path=path, protocol=protocol, rig=rig, rig_path=rig_file, sim_path=sim_file,
                  lines=lines)
