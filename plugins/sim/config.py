"""Parameters of the simulated rig (`config/sim.yaml`), SPEC §4 defaults."""

from __future__ import annotations

from dualtip.supervisor.inputs.rig_config import Model
from dualtip.supervisor.inputs.units import (
    Damping,
    Dimensionless,
    Force,
    Length,
    LengthRate,
    Mass,
    Stiffness,
    SurfaceEnergy,
    Time,
)
from pydantic import Field, model_validator

__all__ = ["SimConfig"]


class Tapping(Model):
    """Tapping-mode amplitude versus tip–surface gap (``dualtip.plugins.sim.tapping``), and
    what a tip pressing on a free sphere does to it."""

    free_amplitude: Length = Field(gt=0, description="A0 far from any surface, m")
    touch_amplitude: Length = Field(gt=0, description="amplitude at touch (gap 0), m")
    residual: Length = Field(gt=0, description="amplitude approached as the tip presses on, m")
    bend: Length = Field(gt=0, description="length over which the amplitude bends from the "
                         "residual (pressed) to the gap (intermittent contact), m")
    onset: Length = Field(gt=0, description="width of the fade from the gap to A0, m")
    noise: Length = Field(ge=0, description="rms amplitude noise per sample, m")
    press_depth: Length = Field(ge=0, description="how far a tip presses into a free sphere "
                                "before the sphere rolls ahead of it, m")
    tap_nudge: Length = Field(ge=0, description="nudge a free sphere gets each time a tip "
                              "starts pressing on it, m")

    @model_validator(mode="after")
    def _ordered(self) -> Tapping:
        if not self.residual < self.touch_amplitude < self.free_amplitude - self.onset:
            raise ValueError("needs residual < touch_amplitude < free_amplitude − onset, got "
                             f"{self.residual:g} m, {self.touch_amplitude:g} m, "
                             f"{self.free_amplitude:g} m − {self.onset:g} m")
        return self


class Adhesion(Model):
    """Contact mechanics of sphere–substrate, sphere–sphere and sphere–tip contacts."""

    model: str = Field(pattern="^(dmt|jkr)$", description="pull-off model: dmt (2πRW) or jkr "
                       "(1.5πRW), contacts.PULL_OFF")
    work: SurfaceEnergy = Field(gt=0, description="work of adhesion W, J/m²")
    spread: Dimensionless = Field(ge=0, lt=1, description="per-sphere ± fraction of W")
    rolling_resistance: Dimensionless = Field(ge=0, description="fraction of the pull-off force")
    friction: Dimensionless = Field(ge=0, description="sphere–sphere sliding friction "
                                    "coefficient, on the pair's adhesive load "
                                    "(contacts.push)")
    contact_stiffness: Stiffness = Field(gt=0, description="sphere–substrate stiffness, N/m")
    snap_range: Length = Field(ge=0, description="gap at which a surface snaps into contact, m")


class Grip(Model):
    """The sphere held between the tips."""

    friction: Dimensionless = Field(gt=0, description="tip–sphere friction coefficient")
    lateral_stiffness: Stiffness = Field(gt=0, description="cantilever stiffness along x, N/m")
    stiffness: Stiffness = Field(gt=0, description="squeeze stiffness of one contact along x, N/m")
    contact_stiffness: Stiffness = Field(gt=0, description="vertical stiffness of one tip–sphere "
                                         "contact (the sphere held by friction on a tip), N/m")
    tip_adhesion: Force = Field(ge=0, description="pull-off of a tip snapped onto a surface, N")


class Nanostage(Model):
    readback_noise: Length = Field(ge=0, description="rms readback noise, m")
    settle_time: Time = Field(gt=0, description="time to settle on a step (≈ 4 τ), s")


class Piezotube(Model):
    hysteresis: Dimensionless = Field(ge=0, lt=1, description="loop width, fraction of span")
    hysteresis_span: Length = Field(gt=0, description="excursion over which the loop is full, m")
    drift: LengthRate = Field(ge=0, description="creep speed in a random direction, m/s")


class Microscope(Model):
    sigma: Length = Field(ge=0, description="per-axis error of one look (one frame), m")


class MapError(Model):
    """How far the truth lies from the protocol's map (``dualtip.plugins.sim.setup``)."""

    position: Length = Field(ge=0, description="σ per axis (normal) of a true centre's x and y "
                             "about the map's, m")
    radius: Length = Field(ge=0, description="half-width of the uniform error of a true radius "
                           "about the map's, m")


class HandleDynamics(Model):
    mass: Mass = Field(gt=0, description="moving mass of the handle, kg")
    damping: Damping = Field(ge=0, description="viscous damping of the device, N·s/m")


class Operator(Model):
    """Impedance of the simulated operator's hand and their habits."""

    stiffness: Stiffness = Field(gt=0, description="hand stiffness towards the intent, N/m")
    damping: Damping = Field(ge=0, description="hand damping, N·s/m")
    reaction_time: Time = Field(ge=0, description="delay before reacting to a prompt, s")
    speed: LengthRate = Field(gt=0, description="typical hand speed, m/s")
    fine_speed: LengthRate = Field(gt=0, description="hand speed lifting and placing, m/s")
    grip_force: Force = Field(gt=0, description="summed tip force the operator squeezes to, N")
    transport_height: Length = Field(gt=0, description="sphere height kept in feel, m")
    stack_clearance: Length = Field(
        0.4e-6, gt=0, description="feel, placing onto spheres: how far the carried sphere is "
        "kept above the tallest other sphere of the scene (as the protocol gives them), m")
    settle: Time = Field(gt=0, description="how long the hand waits for the display to settle, s")


class Faults(Model):
    """Sizes of the faults ``--sim-fault`` injects (``dualtip.plugins.sim.faults``)."""

    drift_rate: LengthRate = Field(gt=0, description="growth of the amplitude offset, m/s")
    spike_force: Force = Field(gt=0, description="deflection spike on Tip I, N")
    spike_duration: Time = Field(gt=0, description="length of the spike, s")


class SimConfig(Model):
    """Everything the simulated rig needs beyond the rig configuration."""

    tapping: Tapping
    force_noise: Force = Field(ge=0, description="rms deflection-force noise per sample, N")
    adhesion: Adhesion
    grip: Grip
    nanostage: Nanostage
    piezotube: Piezotube
    sample_drift: LengthRate = Field(ge=0, description="random-walk drift of the sample, m/√s")
    microscope: Microscope
    map_error: MapError
    calibration_spread: Dimensionless = Field(
        ge=0, lt=0.3, description="relative σ (normal) of each true constant about its "
        "calibrated value: β, k_n·S_n per tip, the piezotube's hysteresis and gain")
    handle: HandleDynamics
    operator: Operator
    coarse_height: Length = Field(gt=0, description="tip height the operator sets by eye, m")
    coarse_clearance: Length = Field(gt=0, description="gap the operator leaves to the sphere, m")
    faults: Faults
    map_offsets: dict[str, tuple[Length, Length]] = Field(
        default_factory=dict, description="sphere id → (dx, dy), m: the true centre's offset "
        "from the protocol's map (a wrong map, for tests)")
    map_radius_offsets: dict[str, Length] = Field(
        default_factory=dict, description="sphere id → dr, m: the true radius's offset from "
        "the protocol's map (a wrong map, for tests)")
