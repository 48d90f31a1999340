"""What the supervisor remembers while it runs a task: latched values and set-points."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from dualtip.supervisor.inputs.rig_config import Couplings, RigConfig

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
    it may end. Per tip (``"I"``, ``"II"``): the free amplitude ``A0`` (m), the grasp line
    ``y0`` (m, in that tip's coordinate), the guide fit and its collector, the full contact
    (``dualtip.supervisor.estimation.measurements.Contact``) and the sample-frame origin of
    the tip's frame (x, y; m). Pick-and-place: the grip forces ``F_I0``, ``F_II0`` and
    ``F0`` (N), the pull-off height ``z_PO`` (m), the nanostage readback at grasp (m).
    """

    index: int
    task: Any
    couplings: Couplings
    tolerance: float = math.nan
    target: tuple[float, float, float] | None = None
    free_amplitude: dict[str, float] = field(default_factory=dict)
    grasp_line: dict[str, float] = field(default_factory=dict)
    fits: dict[str, Any] = field(default_factory=dict)
    collectors: dict[str, Any] = field(default_factory=dict)
    contact_points: dict[str, Any] = field(default_factory=dict)
    contacts: dict[str, Any] = field(default_factory=dict)
    frames: dict[str, tuple[float, float]] = field(default_factory=dict)
    grip: tuple[float, float] = (math.nan, math.nan)
    grip_offset: float = math.nan
    pull_off_height: float = math.nan
    pickup: tuple[float, float, float] | None = None
    outcome: str | None = None
    notes: dict[str, Any] = field(default_factory=dict)


@dataclass(slots=True)
class RunContext:
    """State shared by all phases of a run: config, the actuators' last set-points, and the
    scene estimate (``dualtip.supervisor.estimation.scene.SceneEstimate``) every plan uses."""

    config: RigConfig
    registry: Any
    setpoints: dict[str, list[float]]
    tasks: list[TaskContext]
    scene: Any
    current: int = 0
    dt: float = 1e-3
    events: list[tuple[float, str, str, str]] = field(default_factory=list)

    @property
    def task(self) -> TaskContext:
        return self.tasks[self.current]
