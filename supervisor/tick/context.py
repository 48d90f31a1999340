"""What the supervisor remembers while it runs a task: latched values and set-points."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from dualtip.supervisor.inputs.rig_config import Couplings, RigConfig
from dualtip.supervisor.tick.offload import Offload

__all__ = ["Command", "RunContext", "TaskContext"]


@dataclass(slots=True)
class Command:
    """One tick's output: a set-point for the driven actuator (m) and the haptic force (N)."""

    actuator: str | None = None
    setpoint: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass(slots=True)
class TaskContext:
    """Values latched during one task (one sphere), by the phase that measured them.

    ``target`` is the centre (x, y, z; m, sample frame) the sphere is to end at, resolved
    from the scene estimate when the task starts; ``tolerance`` (m) how far from it in x–y
    it may end. Per tip (``"I"``, ``"II"``): the free amplitude ``A0`` (m), the approach onto
    the substrate and the amplitude curve identified from it
    (``dualtip.supervisor.estimation.amplitude``), the grasp line ``y0`` (m, in that tip's
    coordinate), the guide fit and its collector, the full contact
    (``dualtip.supervisor.estimation.measurements.Contact``) and the sample-frame origin of
    the tip's frame (x, y; m). Pick-and-place: the grip forces ``F_I0``, ``F_II0`` and
    ``F0`` (N), the pull-off height ``z_PO`` (m), the transport spring ``k_z`` set from the
    residual force at pull-off when the task asks for a transport height (N/m, nan
    otherwise), the nanostage readback at grasp (m), and the vertical stop: the nanostage
    z (m) at which placing found the force back at ``F0`` (nan until then). ``carried``:
    a detector's check carried from one leaf into the next of the same task, by detector
    name (the push's followed centre and rolling level from ``push`` into ``seek``).
    """

    index: int
    task: Any
    couplings: Couplings
    tolerance: float = math.nan
    target: tuple[float, float, float] | None = None
    free_amplitude: dict[str, float] = field(default_factory=dict)
    approaches: dict[str, Any] = field(default_factory=dict)
    amplitude_curves: dict[str, Any] = field(default_factory=dict)
    grasp_line: dict[str, float] = field(default_factory=dict)
    fits: dict[str, Any] = field(default_factory=dict)
    collectors: dict[str, Any] = field(default_factory=dict)
    contact_points: dict[str, Any] = field(default_factory=dict)
    contacts: dict[str, Any] = field(default_factory=dict)
    frames: dict[str, tuple[float, float]] = field(default_factory=dict)
    grip: tuple[float, float] = (math.nan, math.nan)
    grip_offset: float = math.nan
    pull_off_height: float = math.nan
    transport_stiffness: float = math.nan
    pickup: tuple[float, float, float] | None = None
    vertical_stop: float = math.nan
    outcome: str | None = None
    notes: dict[str, Any] = field(default_factory=dict)
    carried: dict[str, Any] = field(default_factory=dict)


@dataclass(slots=True)
class RunContext:
    """State shared by all phases of a run: config, the actuators' last set-points, and the
    scene estimate (``dualtip.supervisor.estimation.scene.SceneEstimate``) every plan uses.

    ``piezotube`` is the piezotube's hysteresis compensation the rig's commands go through
    (``dualtip.supervisor.estimation.hysteresis.PlayInverse``; None when switched off);
    ``calibration`` what the run identified on the rig (e.g. ``{"piezotube": {...}}``, the
    summary's ``calibration``); ``offload`` the lane for computations taken off the tick
    (``dualtip.supervisor.tick.offload``: the guide's fits, a retract's amplitude curve,
    the calibration's play fit, Tip I's sphere size).
    """

    config: RigConfig
    registry: Any
    setpoints: dict[str, list[float]]
    tasks: list[TaskContext]
    scene: Any
    current: int = 0
    dt: float = 1e-3
    events: list[tuple[float, str, str, str]] = field(default_factory=list)
    piezotube: Any = None
    calibration: dict[str, Any] = field(default_factory=dict)
    offload: Offload = field(default_factory=Offload)

    @property
    def task(self) -> TaskContext:
        return self.tasks[self.current]
