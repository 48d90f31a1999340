"""The rig configuration: the published constants of the rig, validated at the edge.

`config/rig.yaml` holds the values of the method (SPEC §1, §3). Everything is SI floats
once loaded; YAML may write units ("0.3 um", "2.8 N/m").
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

from dualtip.supervisor.inputs.hardware import Hardware
from dualtip.supervisor.inputs.units import (
    Dimensionless,
    Force,
    Frequency,
    Length,
    LengthPerVolt,
    LengthRate,
    RandomWalk,
    Stiffness,
    Time,
)
from dualtip.supervisor.inputs.yaml_lines import (
    InputError,
    InputErrors,
    LineMap,
    load_yaml,
    locate,
)
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

__all__ = [
    "ActuatorName",
    "Calibration",
    "Cantilever",
    "Couplings",
    "Guide",
    "Haptic",
    "Hardware",
    "Limit",
    "Model",
    "OverridesAt",
    "PickPlace",
    "PiezotubeModel",
    "RigConfig",
    "Safety",
    "SceneEstimate",
    "Stage",
    "Survey",
    "Timeouts",
    "load_model",
    "validate_model",
]

ActuatorName = Literal["motorized", "manual", "piezotube", "nanostage"]
Vec3 = tuple[Length, Length, Length]


class Model(BaseModel):
    """Base of every configuration model: unknown keys are errors, values are frozen and
    finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


@dataclass(frozen=True, slots=True)
class Limit:
    """Marks a safety limit (``Annotated[Force, Limit("lower", "N")]``): an inline override
    may move it only towards ``safer`` (``"lower"`` or ``"higher"``) from the value of the
    rig file it overrides, never loosen it. ``unit`` is for messages."""

    safer: Literal["lower", "higher"]
    unit: str

    def loosens(self, base: float, value: float) -> bool:
        return value > base if self.safer == "lower" else value < base


class Stage(Model):
    """One positioning stage; positions run over ``±travel/2`` about its centre (m)."""

    travel: Annotated[Vec3, Limit("lower", "m")] = Field(description="full travel per axis, m")
    resolution: Length = Field(gt=0, description="smallest step, m")
    closed_loop: bool = Field(description="True when the stage reports its position")
    max_step: Annotated[Length, Limit("lower", "m")] = Field(
        gt=0, description="largest set-point change per tick, m")

    @model_validator(mode="after")
    def _positive_travel(self) -> Stage:
        if min(self.travel) <= 0:
            raise ValueError("travel must be positive on every axis")
        return self


class Stages(Model):
    """The four stages of SPEC §1."""

    motorized: Stage
    manual: Stage
    piezotube: Stage
    nanostage: Stage


class Cantilever(Model):
    """Optical-lever constants of one cantilever (Eq. 1 and Eq. 2)."""

    beta: LengthPerVolt = Field(gt=0, description="amplitude per photodiode volt, m/V (Eq. 1)")
    k_n: Stiffness = Field(gt=0, description="normal stiffness, N/m (Eq. 2)")
    S_n: LengthPerVolt = Field(gt=0, description="static sensitivity, m/V (Eq. 2)")


class Cantilevers(Model):
    I: Cantilever  # noqa: E741 - the method's name for Tip I
    II: Cantilever


class Haptic(Model):
    """The 3-DoF haptic device and the displacement scaling."""

    workspace: Vec3 = Field(description="half-range of the handle per axis, m")
    force_limit: Annotated[Force, Limit("lower", "N")] = Field(
        gt=0, le=3.0, description="per-axis force limit, N (never > 3)")
    alpha_d: Dimensionless = Field(gt=0, description="actuator metres per handle metre")


class TipHeightSigma(Model):
    """σ (m) of each tip's height as measured before its exploration (the ``drifting``
    estimator's prior on it), from the rig's characterisation (rig.yaml says how)."""

    I: Length = Field(gt=0)  # noqa: E741 - the method's name for Tip I
    II: Length = Field(gt=0)


class Guide(Model):
    """Exploration and virtual-guide parameters (Eq. 5–7)."""

    points: int = Field(ge=4, description="contact points n before the fit")
    spacing: Length = Field(gt=0, description="minimum spacing d between kept points, m")
    window: tuple[float, float] = Field(description="kept amplitude window, fractions of A0")
    estimator: str = Field(description="name of the guide estimator")
    on_line: Length = Field(30e-9, gt=0,
                            description="|y − y0| within which the tip is on the grasp line, m")
    height_sigma: TipHeightSigma = Field(
        default_factory=lambda: TipHeightSigma(I=5e-9, II=20e-9),
        description="σ of each tip's measured height, m (the drifting fit's prior)")


class Couplings(Model):
    """Coefficients of the feedback laws (SPEC §3)."""

    alpha_a: Stiffness = Field(gt=0, description="Eq. 3 amplitude scaling, N/m")
    k_x: Stiffness = Field(ge=0, description="Eq. 3 contact spring, N/m")
    A_CP: Length = Field(gt=0, description="Eq. 3 full-contact amplitude, m")
    k_y: Stiffness = Field(ge=0, description="Eq. 4 grasp-line spring, N/m")
    alpha_f_feel: Dimensionless = Field(gt=0, description="Eq. 9 force scaling, N/N")
    alpha_f_assist: Dimensionless = Field(gt=0, description="Eq. 10 force scaling, N/N")
    k_z: Stiffness = Field(ge=0, description="Eq. 10 transport spring, N/m")


class Alignment(Model):
    """Automatic substrate detection (SPEC §2 step 1)."""

    h0: Length = Field(gt=0, description="tip height above the substrate during alignment, m")
    approach_speed: LengthRate = Field(gt=0, description="lowering speed while searching, m/s")
    detect_drop: Length = Field(gt=0, description="amplitude drop below A0 that means surface, m")
    settle_time: Time = Field(ge=0, description="wait after the retract before alignment, s")
    curve_speed: LengthRate = Field(
        0.5e-6, gt=0, description="the descent slows to this once the amplitude has dropped "
        "detect_drop below A0: the approach through the amplitude curve, m/s")
    touch_force: Force = Field(
        0.3e-6, gt=0, description="the substrate detection lowers a tip until it presses the "
        "substrate with this force above its free reading, N: the approach then spans the "
        "amplitude curve down to the guide window and the force line gives the touch")
    stack_level: Length = Field(
        0.0, ge=0, description="nanostage z set before a task that places onto spheres, m: "
        "the sample rises this much under the tips (stopping early if a tip senses a "
        "surface), leaving the lift more of the z travel")


class PickPlace(Model):
    """Event thresholds of grasp, pick-and-place and release (SPEC §2 steps 4–6, Table III).

    Forces are the summed tip force ``F_ao`` against the grip offset ``F0`` (N); heights
    are the sphere's ``z`` above its pick-up height (m). Level detectors need ``samples``
    consecutive samples so that one noisy sample (≈ 1.4 nN rms on the sum) cannot fire them.
    """

    record_time: Time = Field(gt=0, description="averaging of F_I0, F_II0 at grasp, s")
    lift_force: Force = Field(gt=0, description="F_ao this far below F0: lift-off begun, N")
    pull_off_jump: Force = Field(gt=0, description="rise of F_ao within the window: pull-off, N")
    pull_off_window: Time = Field(gt=0, le=1.0,
                                  description="span of the pull-off jump (≤ 1 s), s")
    pull_off_stall: Length = Field(
        100e-9, gt=0, description="lift past the deepest pull with F_ao no lower: the "
        "force no longer follows the stage, the pull-off (a jump the slid grip hid), m")
    lost_force: Force = Field(gt=0, description="both |F_I|, |F_II| below this: lost, N")
    detach_margin: Length = Field(gt=0, description="z beyond z_PO: detached / descending, m")
    transport_start: Length = Field(gt=0, description="horizontal travel: transport begun, m")
    place_drop: Length = Field(gt=0, description="z below the transport height: placing, m")
    contact_tolerance: Force = Field(gt=0, description="F_ao back within this of F0: placed, N")
    samples: int = Field(ge=1, description="consecutive samples a level detector needs")
    release_distance: Length = Field(gt=0, le=1e-4, description="each tip moves apart along y "
                                     "(at most 100 µm: beyond any stage's fine travel), m")
    release_speed: LengthRate = Field(gt=0, description="speed of the tips moving apart, m/s")
    k_z_range: tuple[Stiffness, Stiffness] = Field(
        (1e4, 1e7), description="bounds of the transport spring k_z set at pull-off from the "
        "residual force for a task's transport_height, N/m")

    @model_validator(mode="after")
    def _ordered_k_z(self) -> PickPlace:
        low, high = self.k_z_range
        if not 0 < low <= high:
            raise ValueError(f"k_z_range needs 0 < low <= high, got {self.k_z_range}")
        return self


class Safety(Model):
    """Limits the supervisor enforces after every coupling. An inline override may only
    tighten them (``Limit``); ``fault_ramp`` may only lengthen, up to 1 s (a fault must
    take the force off the hand promptly, never in one tick)."""

    force_limit: Annotated[Force, Limit("lower", "N")] = Field(
        gt=0, le=3.0, description="per-axis haptic force limit, N")
    stale_after: Annotated[Time, Limit("lower", "s")] = Field(
        gt=0, description="a measurement older than this is stale, s")
    fault_ramp: Annotated[Time, Limit("higher", "s")] = Field(
        gt=0, le=1.0, description="time to ramp the haptic force to zero (≤ 1 s), s")
    max_overruns: Annotated[int, Limit("lower", "")] = Field(
        ge=1, description="consecutive overruns that raise a fault")
    max_tip_force: Annotated[Force, Limit("lower", "N")] = Field(
        gt=0, description="measured force on a tip that faults, N")
    amplitude_excess: Annotated[Length, Limit("lower", "m")] = Field(
        gt=0, description="amplitude above the latched free amplitude A0 that faults, m")


class Timeouts(Model):
    """How long each phase group of a task (coarse, alignI, …, release) may last, from its
    entry, before the supervisor stops it: the task is marked ``timed out`` and the run
    faults with the reason; the operator may ``reset`` (retry that phase with a fresh
    budget) or ``abort``. Time in a hold or waiting for the operator's ``confirm`` does not
    count."""

    phase: Time = Field(300.0, gt=0, description="limit of a group not named in groups, s")
    groups: dict[str, Time] = Field(default_factory=dict,
                                    description="limit per phase group name, s")

    def of(self, group: str) -> float:
        """The limit of phase group ``group`` (s)."""
        return self.groups.get(group, self.phase)

    @model_validator(mode="after")
    def _positive(self) -> Timeouts:
        bad = sorted(name for name, limit in self.groups.items() if not limit > 0)
        if bad:
            raise ValueError(f"timeouts of {', '.join(bad)} must be positive times")
        return self


class PiezotubeModel(Model):
    """The piezotube's calibrated model, compensated by the supervisor
    (`dualtip.supervisor.estimation.hysteresis`): one play operator of full width
    ``hysteresis_span`` weighing ``hysteresis`` against the command, times ``gain`` (tube
    metres per commanded metre). These are the rig's last calibration; each run identifies
    them again on the rig (the coarse ``calibrate`` leaf,
    ``dualtip.plugins.automations.calibrate``) and compensates with what it found. Without
    the section: no hysteresis until identified."""

    hysteresis: Dimensionless = Field(
        0.0, ge=0, lt=1, description="weight of the play: lag after a long excursion is "
        "hysteresis·span/2")
    hysteresis_span: Length = Field(1e-6, gt=0, description="full width of the play, m")
    gain: Dimensionless = Field(1.0, gt=0, description="tube metres per commanded metre")
    creep: LengthRate = Field(0.0, ge=0, description="speed of the tube's creep, direction "
                              "unknown, m/s (the drifting fit's prior on Tip II)")
    compensate: bool = Field(True, description="pre-compensate the piezotube's set-points")


class Calibration(Model):
    """The piezotube's identification during coarse positioning (the ``calibrate`` leaf):
    with Tip II over the bare substrate, the nanostage holds the tapping amplitude at the
    gap ``level`` while the tube sweeps ``leg`` down, up and down again at ``speed``."""

    enabled: bool = Field(True, description="identify the piezotube in the first task with "
                          "Tip II (else rig.yaml's piezotube_model stays)")
    level: Length = Field(150e-9, gt=0, description="gap kept under Tip II during the sweep, m")
    leg: Length = Field(1.5e-6, gt=0, description="length of each leg of the tube's sweep, m "
                        "(identifies hysteresis spans up to 0.9 of it)")
    speed: LengthRate = Field(5e-6, gt=0, description="speed of the tube's sweep, m/s")
    max_residual: Length = Field(5e-9, gt=0, description="rms misfit of the tube model above "
                                 "which the identification is refused, m")


class Push(Model):
    """Pushing a sphere along the substrate with Tip I (``push`` task)."""

    back_off: Length = Field(1.5e-6, gt=0, description="Tip I backs off this far after a push, m")
    overshoot: Length = Field(0.0, ge=0, description="push this far past the target, m")
    touch_drop: Length = Field(3e-9, gt=0, description="a window's mean amplitude this far "
                               "below its rolling level is the pushed sphere touching another, m")
    slide_drop: Length = Field(1e-9, gt=0, description="a long window's mean amplitude this "
                               "far below its rolling level is the pushed sphere sliding round "
                               "one it met obliquely, m")
    overtravel: float = Field(4.0, ge=0, description="a push towards a target relative to other "
                              "spheres seeks the touch up to this many of the target's σ past "
                              "it (the scene estimate's σ propagated through the target)")
    overtravel_limit: Length = Field(0.5e-6, ge=0, description="the overtravel's cap, m")
    seek: float = Field(1.0, ge=0, description="a push towards a target relative to other "
                        "spheres enters ``push.seek`` (the screen asks to push slowly) once "
                        "its followed centre is within this many of the target's σ of it")


class Survey(Model):
    """Measuring the spheres a stacking task places onto (``survey`` phase, method §8): Tip I
    is raised over them, lowered onto each one's top and read there through its amplitude
    curve; a sphere on the substrate is half as large as its top is high."""

    speed: LengthRate = Field(10e-6, gt=0, description="Tip I's speed between the tops, m/s")
    clearance: Length = Field(1e-6, gt=0, description="Tip I travels this far above the "
                              "highest estimated top (3σ included), and starts each descent "
                              "this far above the top it goes to, m")
    back_off: Length = Field(1.5e-6, ge=0, description="Tip I first moves this far along −x, "
                             "away from the sphere it was placed beside, before it rises, m")
    touch_share: Dimensionless = Field(0.5, gt=0, lt=1, description="the descent stops once "
                                       "the amplitude is this share of A0 (tapping, not "
                                       "pressing: a pressed sphere rolls), -")
    average: Time = Field(0.1, gt=0, description="amplitude and readback averaged there, s")
    settle: Time = Field(0.05, ge=0, description="wait before averaging, s")
    reach: Length = Field(1e-6, gt=0, description="a descent this far below the estimated "
                          "top (beyond its 3σ) without the touch fails the survey, m")


class SceneEstimate(Model):
    """The scene estimate (SPEC §7, ``dualtip.supervisor.estimation.scene``): how good the
    protocol's map is, how fast an estimate ages, where the stages sit in the sample frame,
    and how close to its target a sphere must end."""

    map_sigma: Length = Field(0.3e-6, gt=0,
                              description="per-axis σ of the map's sphere centres, m")
    map_radius_sigma: Length = Field(0.2e-6, gt=0, description="σ of the map's radii, m")
    drift: RandomWalk = Field(
        1e-9, ge=0, description="sample drift against the tips, a random walk, m/√s: an "
        "estimate's variance grows by its square per second")
    registration: Vec3 = Field(
        (0.0, 0.0, 0.0), description="sample-frame position of the motorized stage's origin "
        "with the nanostage at zero, m (calibrated): Tip I is at motorized − nanostage + this")
    tolerance: Length = Field(150e-9, gt=0,
                              description="x–y distance to its target a task may end at, m")


class RigConfig(Model):
    """Everything the supervisor knows about the rig (`config/rig.yaml`)."""

    stages: Stages
    cantilevers: Cantilevers
    haptic: Haptic
    couplings: Couplings
    guide: Guide
    alignment: Alignment
    pick_place: PickPlace
    push: Push = Push()
    survey: Survey = Survey()
    safety: Safety
    timeouts: Timeouts = Timeouts()
    piezotube_model: PiezotubeModel = Field(default_factory=PiezotubeModel)
    calibration: Calibration = Calibration()
    scene_estimate: SceneEstimate = Field(default_factory=SceneEstimate)
    rate: Frequency = Field(gt=0, le=10_000, description="tick rate of the loop, Hz")
    hardware: Hardware | None = Field(
        None, description="which device serves which role, for the composite rig adapter "
        "(docs/hardware.md); none: the adapter --rig names serves everything")


M = TypeVar("M", bound=BaseModel)


def _deep_merge(base: Any, override: Any) -> Any:
    if isinstance(base, dict) and isinstance(override, dict):
        merged = dict(base)
        for key, value in override.items():
            merged[key] = _deep_merge(base.get(key), value) if key in base else value
        return merged
    return override


@dataclass(frozen=True, slots=True)
class OverridesAt:
    """Where inline overrides were written: the file, its line map and their key path.

    A protocol's ``rig_overrides`` are ``OverridesAt(protocol, lines, ("rig_overrides",))``;
    an error in an overridden key then names the protocol's file, line and key.
    """

    path: Path
    lines: LineMap
    key: tuple[str | int, ...]


def _without_tags(loc: tuple, data: Any) -> tuple:
    """``loc`` without the parts pydantic inserts for unions: a discriminated union's tag
    (``tasks.0.pick_place.target`` is written ``tasks.0.target``) and a union member's name
    (``plugins.list[str]``, ``plugins.Plugins.load``): a text part that is no key of the
    mapping it indexes, unless it is the last (a missing key), or indexes no mapping at all.
    """
    kept, node, known = [], data, True
    for position, part in enumerate(loc):
        if known and isinstance(part, str) and not (isinstance(node, dict) and part in node):
            last = position + 1 == len(loc)
            if not isinstance(node, dict) or not last or "[" in part:
                continue
        kept.append(part)
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            known = False
    return tuple(kept)


def _overridden(loc: tuple, overrides: Any) -> bool:
    """True when the value at ``loc`` was written (or replaced) by ``overrides``."""
    node = overrides
    for part in loc:
        if not isinstance(node, dict):
            return True
        if part not in node:
            return False
        node = node[part]
    return True


def _message(error: dict) -> str:
    if error["type"] == "missing":
        return "required key is missing"
    if error["type"] == "extra_forbidden":
        return "unknown key"
    return error["msg"].removeprefix("Value error, ")


def _most_specific(found: dict[tuple, InputError]) -> list[InputError]:
    """The errors whose key holds no other error's key: an item's error, not the length
    error of its tuple nor the error of another member of its union."""
    keys = list(found)
    return [error for (path, loc), error in found.items()
            if not any(other[0] == path and len(other[1]) > len(loc)
                       and other[1][:len(loc)] == loc for other in keys)]


def validate_model(model: type[M], data: Any, path: str | Path, lines: LineMap, *,
                   overrides: dict | None = None,
                   overrides_at: OverridesAt | None = None) -> M:
    """Validate ``data`` as ``model``; every error becomes an ``InputError`` with its line
    (the most specific: one per key, none for a key holding another error's), raised
    together as ``InputErrors``.

    An error in a key that ``overrides`` wrote is reported where ``overrides_at`` says.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        found: dict[tuple, InputError] = {}
        for error in exc.errors(include_url=False):
            loc = _without_tags(error["loc"], data)
            at_path, at_lines = path, lines
            if overrides_at is not None and overrides and loc and _overridden(loc, overrides):
                at_path, at_lines = overrides_at.path, overrides_at.lines
                loc = (*overrides_at.key, *loc)
            where = locate(loc, at_lines)
            found.setdefault((str(at_path), loc),
                             InputError(at_path, where.line, where.key, _message(error)))
        raise InputErrors(_most_specific(found)) from None


def _loosened(base: BaseModel, merged: BaseModel, overrides: dict,
              loc: tuple = ()) -> Iterator[tuple[tuple, str]]:
    """Every safety limit (``Limit``) that ``overrides`` moved away from ``base``'s value:
    its key path and what is wrong."""
    for name, field in type(merged).model_fields.items():
        if name not in overrides:
            continue
        was, now = getattr(base, name), getattr(merged, name)
        limit = next((m for m in field.metadata if isinstance(m, Limit)), None)
        if limit is not None:
            pairs = zip(was, now, strict=True) if isinstance(now, tuple) else [(was, now)]
            for index, (a, b) in enumerate(pairs):
                if limit.loosens(a, b):
                    key = (*loc, name, index) if isinstance(now, tuple) else (*loc, name)
                    unit = f" {limit.unit}" if limit.unit else ""
                    yield key, (f"a safety limit may only be made {limit.safer} by an "
                                f"override: the rig file has {a:g}{unit}, this asks {b:g}{unit}")
        elif isinstance(now, BaseModel) and isinstance(overrides[name], dict):
            yield from _loosened(was, now, overrides[name], (*loc, name))


def _check_limits(model: type[M], base_data: Any, merged: M, overrides: dict, path: Path,
                  lines: LineMap, overrides_at: OverridesAt | None) -> None:
    try:
        base = model.model_validate(base_data)
    except ValidationError:
        return  # the rig file alone is incomplete: the overrides complete it, nothing to loosen
    at_path, at_lines, prefix = path, lines, ()
    if overrides_at is not None:
        at_path, at_lines, prefix = overrides_at.path, overrides_at.lines, overrides_at.key
    errors = []
    for loc, message in _loosened(base, merged, overrides):
        where = locate((*prefix, *loc), at_lines)
        errors.append(InputError(at_path, where.line, where.key, message))
    if errors:
        raise InputErrors(errors)


def load_model(model: type[M], path: str | Path, overrides: dict | None = None, *,
               overrides_at: OverridesAt | None = None) -> M:
    """Load a YAML file as ``model``, with optional inline overrides merged on top.

    ``overrides_at`` says where the overrides were written, for error messages. An override
    that loosens a safety limit (``Limit``) of the file is an error.
    """
    data, lines = load_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(path, 1, "", "expected a mapping at the top level")
    if not overrides:
        return validate_model(model, data, path, lines)
    merged = validate_model(model, _deep_merge(data, overrides), path, lines,
                            overrides=overrides, overrides_at=overrides_at)
    _check_limits(model, data, merged, overrides, Path(path), lines, overrides_at)
    return merged
