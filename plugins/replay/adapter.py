"""Replaying a recording (``--rig replay:PATH.h5``) to re-analyse a run offline.

Each tick returns the recorded sample: photodiode volts rebuilt from the recorded
amplitudes and forces with the *recorded* rig's constants (so a changed configuration
re-interprets the same signals), the stage readbacks and the handle position; operator
commands come back at the tick they were given. What the supervisor sends (set-points,
haptic forces) is kept for comparison, never fed back.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.records.hdf5 import load
from dualtip.supervisor.registry import PluginError, SetupRequest
from dualtip.supervisor.rig import Reading, Setup

__all__ = ["ReplayClock", "ReplayConsole", "ReplayHaptic", "ReplayRig", "make_setup"]

OPERATOR = "operator"


class ReplayClock:
    """Steps through the recorded ticks: one tick per period."""

    realtime = False

    def __init__(self, times: np.ndarray):
        self._times = times
        self.index = 0

    def now(self) -> float:
        return float(self._times[min(self.index, len(self._times) - 1)])

    def wait_until(self, t: float) -> None:
        self.index += 1


class ReplayRig:
    """Implements ``dualtip.supervisor.rig.Rig`` from recorded columns; records what it is sent."""

    readbacks = frozenset()
    """The recorded readbacks do not follow what a replay is sent (``dualtip check`` skips
    the move checks)."""

    def __init__(self, ticks: dict[str, np.ndarray], rig: RigConfig, clock: ReplayClock):
        self._clock = clock
        c = rig.cantilevers
        self._volts = np.column_stack([
            ticks["amplitude_I_m"] / c.I.beta,
            ticks["amplitude_II_m"] / c.II.beta,
            ticks["force_I_N"] / (c.I.k_n * c.I.S_n),
            ticks["force_II_N"] / (c.II.k_n * c.II.S_n),
        ]).tolist()
        self._t = ticks["t_s"].tolist()
        axes = "xyz"
        self._nanostage = np.column_stack([ticks[f"nanostage_read_{a}_m"] for a in axes]).tolist()
        self._motorized = np.column_stack([ticks[f"motorized_read_{a}_m"] for a in axes]).tolist()
        self._reading = Reading()
        self.sent: dict[str, list[tuple[float, float, float]]] = defaultdict(list)

    def read(self) -> Reading:
        i, r = min(self._clock.index, len(self._t) - 1), self._reading
        r.t = self._t[i]
        r.amplitude_I, r.amplitude_II, r.deflection_I, r.deflection_II = self._volts[i]
        r.nanostage[:] = self._nanostage[i]
        r.motorized[:] = self._motorized[i]
        return r

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        self.sent[actuator].append((x, y, z))

    def stop(self) -> None:
        """Nothing moves in a replay."""


class ReplayHaptic:
    """Implements ``dualtip.supervisor.rig.Haptic``: the recorded handle; forces kept per tick
    (N)."""

    def __init__(self, ticks: dict[str, np.ndarray], clock: ReplayClock):
        self._clock = clock
        self._handle = [tuple(row) for row in np.column_stack(
            [ticks[f"handle_{a}_m"] for a in "xyz"]).tolist()]
        self.forces: list[tuple[float, float, float]] = []

    def position(self) -> tuple[float, float, float]:
        return self._handle[min(self._clock.index, len(self._handle) - 1)]

    def apply_force(self, fx: float, fy: float, fz: float) -> None:
        self.forces.append((fx, fy, fz))


class ReplayConsole:
    """Implements ``dualtip.supervisor.rig.Console``: the operator's recorded commands, on time."""

    def __init__(self, events: list[dict], rig: ReplayRig):
        self._rig = rig
        self._commands: dict[float, list[str]] = defaultdict(list)
        for event in events:
            if event["source"] == OPERATOR:
                self._commands[float(event["t_s"])].append(event["event"])

    def show(self, state: str, prompt: str, display=None) -> None:
        """Nobody watches a replay."""

    def poll(self) -> str | None:
        pending = self._commands.get(self._rig.read().t)
        return pending.pop(0) if pending else None


def make_setup(rig: RigConfig, request: SetupRequest) -> Setup:
    """The ``replay`` adapter; ``request.argument`` is the recording's path."""
    if not request.argument:
        raise PluginError("the replay rig needs a recording: --rig replay:PATH.h5")
    path = Path(request.argument)
    if not path.is_file():
        raise PluginError(f"cannot replay {path}: no such recording")
    recording = load(path)
    recorded_rig = RigConfig.model_validate(recording.metadata["rig_config"])
    ticks = recording.ticks
    clock = ReplayClock(ticks["t_s"])
    replay_rig = ReplayRig(ticks, recorded_rig, clock)
    haptic = ReplayHaptic(ticks, clock)
    duration = len(ticks["t_s"]) / rig.rate
    return Setup(rig=replay_rig, haptic=haptic, console=ReplayConsole(recording.events, replay_rig),
                 clock=clock, duration=duration)
