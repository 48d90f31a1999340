"""Operator core: the hand's impedance, the console, and behaviour dispatch."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
from dualtip.plugins.sim.streams import BlockDoubles
from dualtip.supervisor.machine.hierarchy import AWAITING_CONFIRM

__all__ = ["BEHAVIOURS", "LOOK", "Behaviour", "SimOperator", "behaviour"]

LOOK = 4
"""Frames a person averages looking at the microscope before placing or judging by it
(a moment's look): each look is fresh, σ/2 per axis."""

READY_AFTER = 0.5
"""Share of the reaction time after which the waiting operator prepares its behaviour
(``Behaviour.prepare``) and draws its next random values and looks' noise ahead (not on the
prompt's first ticks, which follow a phase entry's)."""


class Behaviour:
    """What the operator does during one phase.

    ``step`` sets ``op.intent`` (where the hand wants the handle, m, device frame) and may
    ``op.press`` a console command. ``start`` runs once, after the reaction time;
    ``prepare`` once before it, while the operator reads the prompt (what the task and the
    prompt say, never what the operator perceives at the start).
    """

    def prepare(self, op: SimOperator) -> None:
        """Default: nothing to read ahead."""

    def start(self, op: SimOperator) -> None:
        op.intent = list(op.hand)

    def step(self, op: SimOperator, dt: float) -> None:
        """Default: keep the hand where it is."""


class Confirm(Behaviour):
    """Keep the hand still and confirm the step the screen asks about."""

    def start(self, op: SimOperator) -> None:
        super().start(op)
        op.press("confirm")


BEHAVIOURS: dict[str, type[Behaviour]] = {}


def behaviour(*phases: str):
    """Register a ``Behaviour`` class for phases named like ``coarse.place``."""

    def decorate(cls: type[Behaviour]) -> type[Behaviour]:
        for phase in phases:
            BEHAVIOURS[phase] = cls
        return cls

    return decorate


class SimOperator:
    """Implements ``dualtip.supervisor.rig.Console`` and moves the simulated handle.

    ``tasks`` and ``scene`` are the protocol as the researcher wrote it (their plan and their
    map of the sample, not the truth); ``microscope`` gives noisy looks (``sphere``, ``tip``;
    ``top_up`` readies the next looks' noise while the operator waits) and ``controls`` the
    knobs (``dualtip.plugins.sim.rig.Controls``); ``habits`` the operator configuration (hand
    stiffness N/m, damping N·s/m, reaction s). Besides these, the operator perceives the
    handle's force and position and the supervisor's screen (``show``).
    """

    def __init__(self, *, handle, microscope, controls, tasks: list[Mapping[str, Any]],
                 scene: Mapping[str, Mapping[str, Any]], habits, alpha_d: float,
                 rng: np.random.Generator):
        self.handle, self.microscope, self.controls = handle, microscope, controls
        self.tasks, self.scene, self.habits = tasks, scene, habits
        self.alpha_d = alpha_d
        self.rng = BlockDoubles(rng)
        """The operator's draws (``random``, ``uniform``, ``normal``): ``rng``'s values,
        taken ahead in blocks while the operator waits."""
        self.intent = [0.0, 0.0, 0.0]
        self.state = ""
        self.phase = ""
        self.prompt = ""
        self.display = None
        self.task_index = 0
        self.elapsed = 0.0
        self.memory: dict[str, Any] = {}
        self._commands: deque[str] = deque()
        self._pressed: list[tuple[int, str, str, str]] = []
        self._behaviour: Behaviour = Behaviour()
        self._started = True
        self._prepared = True

    # -- perception -----------------------------------------------------------------------

    @property
    def hand(self) -> tuple[float, float, float]:
        """Where the operator's hand (the handle) is, m."""
        return self.handle.position()

    @property
    def felt(self) -> tuple[float, float, float]:
        """The force the operator feels on the handle, N."""
        f = self.handle.force
        return f[0], f[1], f[2]

    @property
    def task(self) -> Mapping[str, Any]:
        return self.tasks[self.task_index]

    # -- console ----------------------------------------------------------------------------

    def show(self, state: str, prompt: str, display=None) -> None:
        """The supervisor's screen changed: a new phase and what it asks for.

        Asked to confirm an automatic step of the same phase, the operator lets go of what
        it was doing and confirms once it has read the prompt (its reaction time).
        """
        if state == self.state and prompt.endswith(AWAITING_CONFIRM):
            self.prompt, self._behaviour = prompt, Confirm()
            self.elapsed, self._started, self._prepared = 0.0, False, False
            return
        self.state, self.prompt, self.display = state, prompt, display
        head, _, rest = state.partition(".")
        if head.startswith("task") and head[4:].isdigit():
            self.task_index = int(head[4:]) - 1
            self.phase = rest
        else:
            self.phase = state
        self._behaviour = BEHAVIOURS.get(self.phase, Behaviour)()
        self.elapsed = 0.0
        self._started = self._prepared = False

    def press(self, command: str) -> None:
        self._commands.append(command)
        self._pressed.append((self.task_index, self.task["sphere"], self.phase, command))

    def take_pressed(self) -> list[tuple[int, str, str, str]]:
        """The commands pressed since the last call, as ``(task_index, sphere_id, phase,
        command)``: what the console received, for the simulator's scoring (the simulated
        clock passes them on; the operator learns nothing back)."""
        if not self._pressed:
            return []
        pressed, self._pressed = self._pressed, []
        return pressed

    def poll(self) -> str | None:
        return self._commands.popleft() if self._commands else None

    # -- the hand ---------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance the operator by ``dt`` s: react, act, push the handle."""
        self.elapsed += dt
        if not self._started:
            if self.elapsed >= self.habits.reaction_time:
                if not self._prepared:
                    self._behaviour.prepare(self)
                self._started = self._prepared = True
                self._behaviour.start(self)
            elif self.elapsed >= READY_AFTER * self.habits.reaction_time:
                if not self._prepared:  # one thing a tick: the prompt read, then the draws
                    self._prepared = True
                    self._behaviour.prepare(self)
                elif not self.rng.top_up():  # the draws, then the looks' noise, made ready
                    self.microscope.top_up()
        if self._started:
            self._behaviour.step(self, dt)
        handle, habits, intent = self.handle, self.habits, self.intent
        p, v = handle.p, handle.v
        k, b = habits.stiffness, habits.damping
        handle.step(dt, (k * (intent[0] - p[0]) - b * v[0], k * (intent[1] - p[1]) - b * v[1],
                         k * (intent[2] - p[2]) - b * v[2]))

    def move_towards(self, target, dt: float, speed: float | None = None) -> bool:
        """Slide the intent towards ``target`` at the hand's speed; True once there."""
        speed = self.habits.speed if speed is None else speed
        intent = self.intent  # per axis, without the comprehensions (the same sums)
        dx, dy, dz = target[0] - intent[0], target[1] - intent[1], target[2] - intent[2]
        distance = math.sqrt(sum((dx * dx, dy * dy, dz * dz)))
        step = speed * dt
        if distance <= step:
            self.intent = list(target)
            return True
        self.intent = [intent[0] + dx * step / distance, intent[1] + dy * step / distance,
                       intent[2] + dz * step / distance]
        return False
