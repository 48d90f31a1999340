"""Assembly protocols: YAML documents validated into pydantic models.

A protocol names the rig and simulation configuration (paths relative to the protocol
file, with inline overrides), the scene the simulated rig starts from, the plugins to load,
and the tasks to perform in order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from dualtip.supervisor.inputs.rig_config import Model, OverridesAt, RigConfig, load_model
from dualtip.supervisor.inputs.units import Length, Stiffness
from dualtip.supervisor.inputs.yaml_lines import InputError, load_yaml
from pydantic import Field, model_validator

__all__ = ["Loaded", "PickPlace", "Protocol", "Push", "Scene", "SphereSpec", "load_protocol"]

XY = tuple[Length, Length]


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
    target: XY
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
