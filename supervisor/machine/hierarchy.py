"""Builds the hierarchical state machine from a validated protocol, and is its model.

States are ``task<i>.<group>.<leaf>`` (separator ``.``), plus ``done``, ``failed``,
``paused`` and ``fault``. The machine is triggered only when a detector, an automation or
the operator names an event; on entering a leaf, the leaf's plan (``Phase``) is built and
cached, and the loop runs that cache until the next event.

Callback order (transitions): ``before_state_change`` runs ``_leaving`` (remembers the
task leaf left for a hold); ``after_state_change`` runs ``_entered``, which builds the new
phase, shows it on the console and notifies observers.

Holds (``dualtip.supervisor.tick.hold``): ``pause`` from any task state enters ``paused``;
``resume`` re-enters the leaf that was paused (a fresh entry: the handle is clutched again,
couplings reset, an automation restarts). ``fault`` is reachable from every other state; on entry
the haptic force ramps to zero over ``safety.fault_ramp`` and the actuators hold. Only an
operator command leaves it: ``reset`` re-enters the leaf the fault interrupted (as
``resume`` does), ``abort`` ends the run in ``failed``. With nobody to reset (the headless
simulated operator never does) the run ends in ``fault`` once the ramp is complete and the
console had no command pending on that tick (``finished``).

An event the current state does not accept (a detector naming an event its leaf has no
transition for, ``confirm`` where nothing awaits it, a name no state knows) changes nothing:
it is *rejected* — logged once as a warning naming the event and the state, reported to
``reject(t, event, state)`` (the run records it as ``invalid:<event>``) and counted in
``rejected``. Repeats in the same visit of a state are only counted (a detector that
fires every tick must not flood the log or the record).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import Any

from dualtip.supervisor.machine.groups import NEXT, TASK_GROUPS, GroupSpec, LeafSpec
from dualtip.supervisor.machine.overrides import with_overrides
from dualtip.supervisor.rig import Console, Reading
from dualtip.supervisor.tick.context import RunContext, TaskContext
from dualtip.supervisor.tick.hold import Hold
from dualtip.supervisor.tick.phase import Phase
from dualtip.supervisor.tick.signals import Signals
from transitions import MachineError
from transitions.extensions.nesting import HierarchicalMachine, NestedState

__all__ = ["AWAITING_CONFIRM", "INVALID", "TERMINAL", "Supervisor", "build_states"]

log = logging.getLogger(__name__)

AWAITING_CONFIRM = "confirm to continue"
"""How the console prompt ends while an automatic transition waits for the operator."""
INVALID = "invalid:"
"""Prefix of a rejected event as the run records it: ``invalid:confirm``."""

TERMINAL = ("done", "failed", "fault")
"""States a run may end in (``fault`` only once its hold has ramped the force to zero)."""
HOLDS = ("paused", "fault")
IDLE = LeafSpec("idle", "")
ALWAYS_IMMEDIATE = frozenset({"fault", "abort", "lost", "confirm", "again", "pause", "resume",
                              "reset"})


class _State(NestedState):
    separator = "."


class _Machine(HierarchicalMachine):
    state_cls = _State


def _groups(task) -> tuple[str, ...]:
    return TASK_GROUPS[task.kind]


class _ReturnsTo:
    """Condition of ``resume``/``reset``: true for the leaf the hold was entered from."""

    __slots__ = ("leaf",)

    def __init__(self, leaf: str):
        self.leaf = leaf

    def __call__(self, event_data) -> bool:
        return event_data.model.return_to == self.leaf


def build_states(tasks, groups: Mapping[str, GroupSpec]) -> tuple[list[dict], list[dict]]:
    """States and transitions of the whole protocol, as plain data for transitions.

    ``groups`` are the phase groups by name (the registry's ``phase_groups``).
    """
    states: list[Any] = []
    transitions: list[dict] = []
    leaves: list[str] = []
    for index, task in enumerate(tasks, start=1):
        prefix = f"task{index}"
        names = _groups(task)
        children = []
        for position, name in enumerate(names):
            spec = groups[name]
            children.append({
                "name": name,
                "children": [leaf.name for leaf in spec.leaves],
                "initial": spec.leaves[0].name,
            })
            leaves.extend(f"{prefix}.{name}.{leaf.name}" for leaf in spec.leaves)
            after = (f"{prefix}.{names[position + 1]}" if position + 1 < len(names)
                     else f"task{index + 1}" if index < len(tasks) else "done")
            for event, source, dest in spec.transitions:
                if dest == NEXT:
                    target = after
                elif dest in names:
                    target = f"{prefix}.{dest}"
                else:
                    target = f"{prefix}.{name}.{dest}"
                transitions.append({"trigger": event, "source": f"{prefix}.{name}.{source}",
                                    "dest": target})
        states.append({"name": prefix, "children": children, "initial": names[0]})
        transitions.append({"trigger": "abort", "source": prefix, "dest": "failed"})
        transitions.append({"trigger": "pause", "source": prefix, "dest": "paused"})
    states.extend((*TERMINAL, "paused"))
    for event, hold in (("resume", "paused"), ("reset", "fault")):
        transitions.extend({"trigger": event, "source": hold, "dest": leaf,
                            "conditions": [_ReturnsTo(leaf)]} for leaf in leaves)
    transitions.append({"trigger": "abort", "source": list(HOLDS), "dest": "failed"})
    others = [s["name"] if isinstance(s, dict) else s for s in states if s != "fault"]
    transitions.append({"trigger": "fault", "source": others, "dest": "fault"})
    return states, transitions


class Supervisor:
    """The machine's model: routes events, builds the phase of each leaf it enters.

    ``notify`` is called as ``notify(t, event, source, dest)`` after each change (the plugin
    hook and the recorder hang off it); ``reject`` as ``reject(t, event, state)`` for an
    event ``state`` does not accept (see the module docstring). ``prompt`` is what the
    console was last shown.
    """

    def __init__(self, run: RunContext, console: Console, signals: Signals,
                 notify: Callable[[float, str, str, str], None] | None = None,
                 reject: Callable[[float, str, str], None] | None = None):
        self.run, self.console, self.signals = run, console, signals
        self.notify, self.reject = notify, reject
        self.prompt = ""
        self.rejected: dict[tuple[str, str], int] = {}
        """How often each ``(state, event)`` was rejected."""
        self._refused: set[str] = set()
        """Events rejected since the current state was entered."""
        self.reading: Reading | None = None
        self.handle: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.phase: Phase | None = None
        self.pending: str | None = None
        self.fault_reason: str | None = None
        self.faults: list[tuple[float, str]] = []
        self.return_to: str | None = None
        self.state = ""
        states, transitions = build_states([t.task for t in run.tasks],
                                           run.registry.table("phase_groups"))
        self.machine = _Machine(
            model=self, states=states, transitions=transitions, initial=states[0]["name"],
            auto_transitions=False, send_event=True,
            before_state_change=self._leaving, after_state_change=self._entered,
            model_attribute="state",
        )

    # -- events -----------------------------------------------------------------------------

    @property
    def finished(self) -> bool:
        """Done or failed; or in fault with the force ramp complete (nobody reset it)."""
        state = self.state
        if state == "fault":
            return self.phase.settled
        return state in TERMINAL

    def start(self, reading: Reading, handle) -> None:
        """Build the initial leaf's phase (the machine is already in it) and announce it."""
        self.reading, self.handle = reading, handle
        self._enter_leaf(self.state, "start")
        if self.notify is not None:
            self.notify(reading.t, "start", "", self.state)

    def fire(self, event: str, reading: Reading | None = None, handle=None) -> bool:
        """Trigger ``event``; in confirm mode an automatic event waits for ``confirm``.

        While it waits the leaf's plan is replaced by a hold (actuators held, the haptic
        force ramped to zero), so an automation does not go on past what it detected (a
        tip lowered on past the substrate) while nobody has confirmed.
        """
        if reading is not None:
            self.reading, self.handle = reading, handle
        if event == "fault":
            return self.fail(f"fault event in {self.state}")
        if event == "confirm" and self.pending is not None:
            event, self.pending = self.pending, None
        elif event not in ALWAYS_IMMEDIATE and self._waits_for_operator():
            if event in self._refused or event not in self.machine.get_triggers(self.state):
                self._rejected(event)
                return False
            if self.pending is None:
                self.pending = event
                prompt = f"{event}: {AWAITING_CONFIRM}"
                self.phase = Hold(self.state, prompt, self.run.config.safety.fault_ramp)
                self._show(self.state, prompt)
            return False
        return self._trigger(event)

    def fail(self, reason: str) -> bool:
        """Go to ``fault`` for ``reason`` (kept for the summary); no-op when already there."""
        if self.state == "fault":
            return False
        self.fault_reason = reason
        t = self.reading.t if self.reading is not None else 0.0
        self.faults.append((t, reason))
        return self._trigger("fault")

    def _trigger(self, event: str) -> bool:
        """Trigger ``event`` on the machine; True when the state changed. An event the state
        does not accept is rejected (module docstring), never raised to the loop."""
        if event not in self._refused and event in self.machine.events:
            try:
                return self.trigger(event)
            except MachineError:
                pass
        self._rejected(event)
        return False

    def _rejected(self, event: str) -> None:
        state = self.state
        key = (state, event)
        self.rejected[key] = self.rejected.get(key, 0) + 1
        if event in self._refused:
            return
        self._refused.add(event)
        t = self.reading.t if self.reading is not None else 0.0
        log.warning("event %r is not accepted in state %s at t = %.3f s: recorded as %s%s, "
                    "state kept", event, state, t, INVALID, event)
        if self.reject is not None:
            self.reject(t, event, state)

    def _waits_for_operator(self) -> bool:
        if self.finished:
            return False
        return bool(getattr(self.run.task.task, "confirm", False))

    def _leaving(self, event_data) -> None:
        if event_data.transition.dest in HOLDS and self.state.startswith("task"):
            self.return_to = self.state

    def _entered(self, event_data) -> None:
        transition = event_data.transition
        source = transition.source if transition else ""
        self.pending = None
        self._refused.clear()
        self._enter_leaf(self.state, event_data.event.name)
        if self.notify is not None:
            t = self.reading.t if self.reading is not None else 0.0
            self.notify(t, event_data.event.name, source, self.state)

    def _enter_leaf(self, state: str, event: str) -> None:
        run = self.run
        head, _, rest = state.partition(".")
        if head.startswith("task"):
            index = int(head[4:]) - 1
            run.current = index
            group, _, leaf = rest.partition(".")
            spec = with_overrides(run.registry.get("phase_groups", group).leaf(leaf), group,
                                  run.task.task)
        elif state in HOLDS:
            self.phase = Hold(state, self._hold_prompt(state), run.config.safety.fault_ramp)
            self._show(state, self.phase.spec.prompt)
            return
        else:
            spec = IDLE
        self.phase = Phase(state, spec, run, self.reading, self.handle)
        self.phase.latch(run, self.signals)
        prompt = spec.prompt.format(**self._prompt_fields()) if spec.prompt else state
        self._show(state, prompt)

    def _show(self, state: str, prompt: str) -> None:
        """The console's screen: the state, what the operator is asked, the live signals."""
        self.prompt = prompt
        self.console.show(state, prompt, self.signals)

    def _hold_prompt(self, state: str) -> str:
        back = self.return_to or "the start"
        if state == "paused":
            return f"paused in {back}: resume to continue, abort to stop"
        return f"fault: {self.fault_reason}; reset to return to {back}, abort to stop"

    def _prompt_fields(self) -> dict[str, Any]:
        task = self.run.task.task
        target = ", ".join(f"{v * 1e6:.2f}" for v in task.target)
        return {"sphere": task.sphere, "target": f"({target}) µm"}


def new_task_contexts(tasks, couplings) -> list[TaskContext]:
    """One context per task, with the task's coupling parameters (``k_z`` override)."""
    contexts = []
    for index, task in enumerate(tasks):
        params = couplings
        if getattr(task, "k_z", None) is not None:
            params = couplings.model_copy(update={"k_z": task.k_z})
        contexts.append(TaskContext(index=index, task=task, couplings=params))
    return contexts
