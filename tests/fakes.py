"""A rig of fakes for the loop's safety tests: scripted readings, handle, console and clock.

``make_loop`` wires a real ``Supervisor`` and ``Loop`` (config from protocols/pick_place.yaml)
on these fakes; ``spy_plan`` replaces the task's groups by one leaf that drives the
nanostage with a spy coupling on every axis.
"""

from __future__ import annotations

import math
from collections import deque
from functools import cache
from pathlib import Path

from dualtip.supervisor.estimation.scene import SceneEstimate
from dualtip.supervisor.inputs.protocol import load_protocol
from dualtip.supervisor.machine.groups import TASK_GROUPS, GroupSpec, LeafSpec
from dualtip.supervisor.machine.hierarchy import Supervisor, new_task_contexts
from dualtip.supervisor.registry import Provided, build_registry
from dualtip.supervisor.rig import Reading, Setup
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.loop import Loop
from dualtip.supervisor.tick.signals import Signals

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"
DRIVE = "task1.spy.drive"


class FakeClock:
    """Time set by ``wait_until``, which records where it was asked to go (``waits``); a
    tick may 'cost' time through ``spend`` (realtime)."""

    def __init__(self, realtime: bool = False):
        self.realtime = realtime
        self.t = 0.0
        self.waits: list[float] = []

    def now(self) -> float:
        return self.t

    def wait_until(self, t: float) -> None:
        self.waits.append(t)
        self.t = max(self.t, t)


class FakeRig:
    """Readings from ``samples`` (dicts of Reading fields, or None for a fresh default).

    A sample's time stamp is the clock's time unless the sample gives ``t``. ``costs``
    (s per read) advance a realtime clock, as a slow tick would. Moves are recorded.
    """

    def __init__(self, clock: FakeClock, samples=(), costs=()):
        self.clock = clock
        self.samples = deque(samples)
        self.costs = deque(costs)
        self.moves: list[tuple[str, float, float, float]] = []
        self.stopped = 0
        self.reading = Reading(amplitude_I=0.4, amplitude_II=0.4)

    def read(self) -> Reading:
        r = self.reading
        r.t = self.clock.t
        sample = self.samples.popleft() if self.samples else None
        if sample:
            for name, value in sample.items():
                setattr(r, name, value)
        if self.costs:
            self.clock.t += self.costs.popleft()
        return r

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        self.moves.append((actuator, x, y, z))

    def stop(self) -> None:
        self.stopped += 1


class FakeHaptic:
    """Handle positions from ``positions`` (then the last one); records applied forces."""

    def __init__(self, positions=()):
        self.positions = deque(positions)
        self.current = (0.0, 0.0, 0.0)
        self.forces: list[tuple[float, float, float]] = []

    def position(self) -> tuple[float, float, float]:
        if self.positions:
            self.current = self.positions.popleft()
        return self.current

    def apply_force(self, fx: float, fy: float, fz: float) -> None:
        self.forces.append((fx, fy, fz))


class FakeConsole:
    """Commands scheduled per tick (``{tick: command}``), counted by ``poll`` calls."""

    def __init__(self, commands=None):
        self.commands = dict(commands or {})
        self.polls = 0
        self.shown: list[tuple[str, str]] = []

    def show(self, state: str, prompt: str, display=None) -> None:
        self.shown.append((state, prompt))

    def poll(self) -> str | None:
        command = self.commands.get(self.polls)
        self.polls += 1
        return command


class SpyCoupling:
    """Returns ``outputs`` in turn (then 0.0) and records the signals it was called with."""

    __slots__ = ("axis", "outputs", "seen")

    def __init__(self, outputs, seen: list):
        self.axis, self.outputs, self.seen = "x", outputs, seen

    def __call__(self, sig: Signals, dt: float):
        self.seen.append((sig.amplitude, sig.force, sig.amplitude_I, sig.amplitude_II,
                          sig.force_I, sig.force_II, sig.tip_x, sig.tip_y, sig.tip_z))
        return self.outputs.popleft() if self.outputs else 0.0

    def reset(self) -> None:
        """Nothing to forget."""

    def __repr__(self) -> str:
        return "SpyCoupling()"


def spy_plan(monkeypatch) -> None:
    """Make every pick-and-place task one leaf ``spy.drive`` with spy couplings on x, y, z."""
    spec = GroupSpec(
        name="spy",
        leaves=(LeafSpec("drive", "drive", actuator="nanostage", axes="xyz", photodiode="I",
                         tip="I", couplings=(("x", "spy"), ("y", "spy"), ("z", "spy"))),),
        transitions=(),
    )
    _, registry = _loaded()
    monkeypatch.setitem(registry.provided["phase_groups"], "spy", Provided(spec, "tests"))
    monkeypatch.setitem(TASK_GROUPS, "pick_place", ("spy",))


@cache
def _loaded():
    return load_protocol(PROTOCOL), build_registry()


def make_loop(setup: Setup, *, outputs=(), seen=None, rate: float | None = None) -> Loop:
    """A real supervisor and loop on ``setup``; spy couplings return ``outputs`` in turn."""
    loaded, registry = _loaded()
    rig = loaded.rig
    queue, record = deque(outputs), [] if seen is None else seen
    registry.provided["couplings"]["spy"] = Provided(
        lambda params, axis: SpyCoupling(queue, record), "tests")
    run = RunContext(config=rig, registry=registry,
                     scene=SceneEstimate.from_map(loaded.protocol.scene, rig.scene_estimate),
                     tasks=new_task_contexts(loaded.protocol.tasks, rig.couplings,
                                             rig.scene_estimate.tolerance),
                     setpoints={"nanostage": [0.0] * 3, "piezotube": [0.0] * 3,
                                "motorized": [0.0] * 3})
    supervisor = Supervisor(run, setup.console, Signals())
    return Loop(setup, supervisor, rate=rate or rig.rate, max_time=5.0,
                max_overruns=rig.safety.max_overruns)


def finite(values) -> bool:
    return all(isinstance(v, float) and math.isfinite(v) for v in values)
