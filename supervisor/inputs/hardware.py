"""The ``hardware:`` section of ``config/rig.yaml``: which device serves which role, and each
device's settings (docs/hardware.md). Absent by default: every run then uses the adapter
``--rig`` names, as before.

Frames: each device lists, for the supervisor's x, y, z, the device axis that serves it and
a direction (+1 or −1), so a device mounted turned or mirrored needs no code. Positions
are SI (m) once loaded; a controller's own unit is given as ``unit`` (metres per unit).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from dualtip.supervisor.inputs.units import (
    Damping,
    Force,
    Length,
    LengthPerVolt,
    LengthRate,
    Mass,
    Time,
    Voltage,
)
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = [
    "DAQSettings",
    "Hardware",
    "OmegaSettings",
    "PIController",
    "PISettings",
    "PhotodiodeChannels",
    "PiezotubeChannels",
]

Role = Literal["haptic", "photodiodes", "nanostage", "motorized", "piezotube", "console",
               "clock"]
"""``dualtip.supervisor.rig.ROLES``, as a type."""
Direction = Literal[1, -1]
Directions = tuple[Direction, Direction, Direction]
Vec3 = tuple[Length, Length, Length]


class Model(BaseModel):
    """Unknown keys are errors, values are frozen (as every configuration model)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class OmegaSettings(Model):
    """A Force Dimension haptic device (Omega class) through ``forcedimension_core``."""

    device: int | None = Field(None, ge=0, description="device index; none: the first found")
    button: int = Field(0, ge=0, le=31, description="the dead-man button's index")
    axes: tuple[Literal["x", "y", "z"], Literal["x", "y", "z"], Literal["x", "y", "z"]] = Field(
        ("x", "y", "z"), description="device axis serving the handle's x, y, z")
    directions: Directions = Field((1, 1, 1), description="+1 or −1 per handle axis")
    origin: Vec3 = Field((0.0, 0.0, 0.0),
                         description="device-frame point that is the handle's origin, m")
    calibration: Literal["require", "auto", "check"] = Field(
        "require", description="require: refuse an uncalibrated device; auto: calibrate it "
        "(it moves by itself: hands off); check: calibrate if needed and verify the endstops")
    gravity_compensation: bool = True
    effector_mass: Mass | None = Field(None, gt=0, description="mass of a custom end effector")
    force_ramp: Time = Field(0.5, gt=0, description="forces ramp in over this after engaging, s")
    brake_speed: LengthRate = Field(
        0.3, gt=0, description="handle speed above which the device brakes and the run "
        "pauses, m/s")
    brake_damping: Damping = Field(10.0, gt=0, description="viscous braking, N·s/m")
    max_force: Force | None = Field(
        None, gt=0, description="the device's own force-norm limit; none: √3 × the per-axis "
        "haptic force limit (the supervisor's ±3 N clamp stays)")

    @model_validator(mode="after")
    def _axes_distinct(self) -> OmegaSettings:
        if len(set(self.axes)) != 3:
            raise ValueError("axes must name x, y and z once each")
        return self


class TCPIP(Model):
    kind: Literal["tcpip"]
    host: str = Field(min_length=1)
    port: int = Field(50000, ge=1, le=65535)
    via: Literal["dll", "socket"] = Field(
        "dll", description="dll: PI's GCS library (ConnectTCPIP); socket: PIPython's own "
        "socket gateway, no PI library needed")


class USB(Model):
    kind: Literal["usb"]
    serial: str = Field(min_length=1, description="the controller's serial number")


class RS232(Model):
    kind: Literal["rs232"]
    port: str = Field(min_length=1, description="COM1, /dev/ttyUSB0 …")
    baudrate: int = Field(115200, gt=0)


Connection = Annotated[TCPIP | USB | RS232, Field(discriminator="kind")]


class PIController(Model):
    """One PI controller driving one stage (x, y, z) through ``PIPython``."""

    connection: Connection
    axes: tuple[str, str, str] = Field(("1", "2", "3"),
                                       description="controller axes serving x, y, z")
    directions: Directions = (1, 1, 1)
    unit: Length = Field(1e-6, gt=0, description="metres per controller position unit")
    centre: Vec3 | None = Field(
        None, description="controller position (m) of the stage's zero; none: the middle of "
        "the controller's travel range (TMN…TMX)")
    reference: Literal["require", "auto", "none"] = Field(
        "require", description="require: refuse unreferenced axes; auto: reference them "
        "(FRF: the stage sweeps its travel); none: absolute sensors, nothing to reference")
    velocity: LengthRate | None = Field(
        None, gt=0, description="closed-loop velocity set with VEL, m/s; none: the controller's")
    timeout: Time = Field(0.02, gt=0, description="longest wait for a controller answer, s")
    error_poll: Time = Field(0.1, gt=0, description="period of the controller error query "
                             "(ERR?), s")


class PISettings(Model):
    """PI controllers by stage: each one given serves that stage's role."""

    nanostage: PIController | None = None
    motorized: PIController | None = None

    @model_validator(mode="after")
    def _one(self) -> PISettings:
        if self.nanostage is None and self.motorized is None:
            raise ValueError("name the nanostage's or the motorized stage's controller")
        return self


class PhotodiodeChannels(Model):
    """One four-quadrant photodiode's analog channels (NI-DAQmx physical channel names)."""

    sum: str = Field(min_length=1, description="total light, V")
    vertical: str = Field(min_length=1, description="top − bottom: the static deflection, V")
    lateral: str | None = Field(None, min_length=1, description="left − right (torsion), V")
    amplitude: str = Field(min_length=1,
                           description="the lock-in's amplitude output (tapping mode), V")
    amplitude_gain: float = Field(
        1.0, gt=0, description="photodiode volts per lock-in output volt (the lock-in's "
        "sensitivity over its full scale)")
    vertical_offset: Voltage | None = Field(
        None, description="vertical volts of the free cantilever; none: averaged at start "
        "(both tips must then be free)")
    min_sum: Voltage = Field(0.5, ge=0, description="a sum below this: laser off the diode")


class PiezotubeChannels(Model):
    """The piezotube's three analog outputs (to its high-voltage amplifier)."""

    channels: tuple[str, str, str] = Field(description="outputs driving x, y, z")
    gain: tuple[LengthPerVolt, LengthPerVolt, LengthPerVolt] = Field(
        description="tube metres per output volt (amplifier gain × tube sensitivity)")
    directions: Directions = (1, 1, 1)
    offset: tuple[Voltage, Voltage, Voltage] = Field((0.0, 0.0, 0.0),
                                                     description="output volts at zero")
    output_range: tuple[Voltage, Voltage] = Field((-10.0, 10.0),
                                                  description="outputs are kept within, V")

    @model_validator(mode="after")
    def _checks(self) -> PiezotubeChannels:
        low, high = self.output_range
        if not low < high:
            raise ValueError("output_range must be [low, high] with low < high")
        if min(self.gain) <= 0:
            raise ValueError("gain must be positive (give the sign in directions)")
        if not all(low <= v <= high for v in self.offset):
            raise ValueError("offset must lie within output_range")
        return self


class DAQSettings(Model):
    """An NI-DAQmx device: photodiode inputs read and piezotube outputs written per tick."""

    photodiodes: dict[Literal["I", "II"], PhotodiodeChannels] | None = None
    piezotube: PiezotubeChannels | None = None
    terminal: Literal["default", "rse", "nrse", "diff"] = "diff"
    input_range: tuple[Voltage, Voltage] = (-10.0, 10.0)
    timeout: Time = Field(0.002, gt=0, description="longest wait for one read or write, s")
    zero_samples: int = Field(200, ge=1, description="samples averaged for a vertical offset")

    @model_validator(mode="after")
    def _checks(self) -> DAQSettings:
        if self.photodiodes is None and self.piezotube is None:
            raise ValueError("name the photodiodes' inputs or the piezotube's outputs")
        if self.photodiodes is not None and set(self.photodiodes) != {"I", "II"}:
            raise ValueError("photodiodes needs both I and II")
        return self


class Hardware(Model):
    """Which adapter serves which role (``NAME[:ARG]``, as ``--rig`` names adapters) and the
    settings of the devices named. A role left out is served by no one: the composite
    adapter then refuses to start, except ``clock`` (a wall clock when any part is real
    hardware) and ``console`` (the terminal)."""

    roles: dict[Role, str] = Field(min_length=1)
    omega: OmegaSettings = Field(default_factory=OmegaSettings)
    pi: PISettings | None = None
    daq: DAQSettings | None = None
    settings: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="settings of other (a lab's own) adapters, by "
        "adapter name; validated by those adapters")
