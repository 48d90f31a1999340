"""Builds the hierarchical state machine from a validated protocol, and is its model.

States are ``task<i>.<group>.<leaf>`` (separator ``.``), plus ``done``, ``failed``,
``paused`` and ``fault``. The machine is triggered only when a detector, an automation or
the operator names an event; on entering a leaf, the leaf's plan (``Phase``) is built and
cached, and the loop runs that cache until the next event.

Callback order (transitions; a transition between two task leaves is compiled into a table,
``leaf_transitions``, and runs the same callbacks without the machine's resolution — into a
leaf resolved at build, as one frame, ``_take``, that does what they do in the same order):
``before_state_change`` runs ``_leaving`` (remembers the
task leaf left for a hold); ``after_state_change`` runs ``_entered``, which builds the new
phase, shows it on the console (with the ``Screen``: the scene estimate of the task's
sphere and its target) and notifies observers. Entering a task's first leaf resolves its
target from the scene estimate (``dualtip.supervisor.estimation.targets``), once; a target
that cannot be resolved faults the run with the reason.

Holds (``dualtip.supervisor.tick.hold``): ``pause`` from any task state enters ``paused``;
``resume`` re-enters the leaf that was paused (a fresh entry: the handle is clutched again,
couplings reset, an automation restarts). ``fault`` is reachable from every other state; on entry
the haptic force ramps to zero over ``safety.fault_ramp`` and the actuators hold. Only an
operator command leaves it: ``reset`` re-enters the leaf the fault interrupted (as
``resume`` does), ``abort`` ends the run in ``failed``. With nobody to reset (the headless
simulated operator never does) the run ends in ``fault`` once the ramp is complete and the
console had no command pending on that tick (``finished``).

Every phase group of a task is bounded in time (``timeouts`` in the rig configuration):
entering a group from another group, a hold or the start arms ``deadline`` (s, the loop's
sample time); while a task leaf runs and no ``confirm`` is awaited, the loop calls
``timed_out`` once the deadline has passed, which marks the task ``timed out`` and faults
with the reason (``reset`` retries the leaf with a fresh budget, ``abort`` stops).

An event the current state does not accept (a detector naming an event its leaf has no
transition for, ``confirm`` where nothing awaits it, a name no state knows) changes nothing:
it is *rejected* — logged once as a warning naming the event and the state, reported to
``reject(t, event, state)`` (the run records it as ``invalid:<event>``) and counted in
``rejected``. Repeats in the same visit of a state are only counted (a detector that
fires every tick must not flood the log or the record).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from typing import Any

from dualtip.supervisor.estimation.scene import SceneEstimate
from dualtip.supervisor.estimation.targets import TargetError, resolve
from dualtip.supervisor.machine.groups import NEXT, GroupSpec, LeafSpec, task_groups
from dualtip.supervisor.machine.overrides import with_overrides
from dualtip.supervisor.machine.screen import Screen
from dualtip.supervisor.registry import describe
from dualtip.supervisor.rig import Console, Reading
from dualtip.supervisor.tick.context import RunContext, TaskContext
from dualtip.supervisor.tick.faults import PluginFault, RigFault
from dualtip.supervisor.tick.hold import Hold
from dualtip.supervisor.tick.interlock import Interlock
from dualtip.supervisor.tick.phase import Phase, Plan, specialise
from dualtip.supervisor.tick.signals import ReadOnlySignals, Signals
from transitions import MachineError
from transitions.extensions.nesting import HierarchicalMachine, NestedState

__all__ = ["AWAITING_CONFIRM", "INVALID", "TERMINAL", "Supervisor", "build_states",
           "leaf_transitions"]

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
    return task_groups(task)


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


def leaf_transitions(states: list, transitions: list[dict]) -> dict[tuple[str, str], str]:
    """The unconditional transitions out of the task leaves, compiled: ``(leaf, event) →``
    the leaf the machine ends in (a group or task destination resolved to its initial
    leaf), as ``HierarchicalMachine`` resolves them — a leaf's own transition before its
    parents', the first of several. Those into a hold, from a parent or with conditions are
    left to the machine.

    A ``HierarchicalMachine`` trigger costs ≈ 250 µs here on a loaded 2-core machine (its
    nested-state resolution), the whole of a 4 kHz period; a dict look-up replaces it on
    the transitions a run takes between leaves (``Supervisor._trigger``). No state has
    enter or exit callbacks, so setting the model's state and running the machine's
    ``before_state_change``/``after_state_change`` callbacks is the whole transition."""
    initial: dict[str, str] = {}

    def walk(prefix: str, children: list) -> None:
        for child in children:
            if not isinstance(child, dict):
                continue
            name = f"{prefix}.{child['name']}" if prefix else child["name"]
            if child.get("children"):
                initial[name] = f"{name}.{child['initial']}"
                walk(name, child["children"])

    walk("", states)
    table: dict[tuple[str, str], str] = {}
    for transition in transitions:
        source = transition["source"]
        if transition.get("conditions") or not isinstance(source, str) or source in initial:
            continue
        dest = transition["dest"]
        while dest in initial:
            dest = initial[dest]
        if dest not in HOLDS:
            table.setdefault((source, transition["trigger"]), dest)
    return table


class _Change:
    """A compiled transition: what the machine's callbacks read of it (``event_data``),
    and, flat for ``Supervisor._take`` (one object a cold entry reads), its event, its
    source and destination, and for a destination leaf resolved at build (``leaf`` true)
    its phase group and timeout (s), task index, spec, ``Plan`` and prompt (None when the
    prompt has fields, formatted on entry)."""

    __slots__ = ("dest", "event", "group", "index", "leaf", "name", "plan", "prompt", "source",
                 "spec", "timeout", "transition")

    def __init__(self, event: str, source: str, dest: str, limit: tuple[str, float] | None,
                 leaf: tuple[int, LeafSpec, Plan | None] | None):
        self.event = _Named(event)
        self.transition = _Transition(source, dest)
        self.name, self.source, self.dest = event, source, dest
        self.leaf = limit is not None and leaf is not None
        self.group, self.timeout = limit if self.leaf else ("", math.inf)
        self.index, self.spec, self.plan = leaf if self.leaf else (-1, IDLE, None)
        self.prompt = _static_prompt(self.spec, dest)


def _static_prompt(spec: LeafSpec, state: str) -> str | None:
    """The prompt ``state`` shows, or None when it has fields (formatted on entry)."""
    prompt = spec.prompt or state
    return None if "{" in prompt else prompt


class _Named:
    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name


class _Transition:
    __slots__ = ("dest", "source")

    def __init__(self, source: str, dest: str):
        self.source, self.dest = source, dest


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
        self.screen = Screen(run, signals)
        self.notify, self.reject = notify, reject
        self.prompt = ""
        self.rejected: dict[tuple[str, str], int] = {}
        """How often each ``(state, event)`` was rejected."""
        self._refused: set[str] = set()
        """Events rejected since the current state was entered."""
        self.unresolved: str | None = None
        """Why the task just started has no target (its references are not in the scene)."""
        self.reading: Reading | None = None
        self.handle: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.phase: Phase | None = None
        self.pending: str | None = None
        self.fault_reason: str | None = None
        self.faults: list[tuple[float, str]] = []
        self.return_to: str | None = None
        self.deadline = math.inf
        """Sample time (s) by which the current phase group must have ended."""
        self._group = ""
        self._fields: tuple[Any, dict[str, Any]] = (None, {})
        """The prompts' fields (`_prompt_fields`) and the task's sphere and target they
        were formatted from."""
        self._entry_fault: str | None = None
        """Why the leaf just entered could not be built (fault once the entry is over)."""
        self.state = ""
        states, transitions = build_states([t.task for t in run.tasks],
                                           run.registry.table("phase_groups"))
        self.machine = _Machine(
            model=self, states=states, transitions=transitions, initial=states[0]["name"],
            auto_transitions=False, send_event=True,
            before_state_change=self._leaving, after_state_change=self._entered,
            model_attribute="state",
        )
        self._confirms = [bool(getattr(t.task, "confirm", False)) for t in run.tasks]
        """Whether each task's automatic events wait for the operator's ``confirm``."""
        self._confirming = any(self._confirms)
        self._view = ReadOnlySignals(signals)
        """What every phase's couplings read (``Phase.latch``)."""
        self._plans: dict[str, Plan] = {}
        self._specs = self._leaf_specs(states)
        self._limits = {state: self._limit_of(state) for state in self._specs}
        """Each task leaf's phase group (``task<i>.<group>``) and its timeout (s), for
        ``_arm_deadline``."""
        self._leaves = {state: (int(state.partition(".")[0][4:]) - 1, spec,
                                self._plans.get(state)) for state, spec in self._specs.items()}
        """Each task leaf's task index, spec and plan, for ``_enter_leaf``."""
        self._leaf_transitions = leaf_transitions(states, transitions)
        self._changes = {key: _Change(key[1], key[0], dest, self._limits.get(dest),
                                      self._leaves.get(dest))
                         for key, dest in self._leaf_transitions.items()}
        """Each compiled transition as the ``_Change`` its callbacks read (built once:
        nothing writes to one)."""
        specialise(run)  # the first entries run specialised code (``tick.phase``)

    def _leaf_specs(self, states: list) -> dict[str, LeafSpec]:
        """Each task leaf's spec with its task's overrides, by state name, resolved once
        when the machine is built (a phase entry, ≈ 0.2 ms of a 4 kHz tick's 0.25 ms, then
        looks it up). A leaf whose spec cannot be resolved here is left to its entry, which
        resolves it (and fails) as it always did."""
        run, specs = self.run, {}
        for index, task_state in enumerate(states[: len(run.tasks)]):
            task = run.tasks[index].task
            for group_state in task_state["children"]:
                group = group_state["name"]
                for leaf in group_state["children"]:
                    try:
                        spec = run.registry.get("phase_groups", group).leaf(leaf)
                        name = f"{task_state['name']}.{group}.{leaf}"
                        specs[name] = with_overrides(spec, group, task)
                        self._plans[name] = Plan(specs[name], run, run.tasks[index])
                    except Exception:  # resolved (and reported) on entry
                        continue
        return specs

    def _limit_of(self, state: str) -> tuple[str, float]:
        """``task<i>.<group>`` of a task leaf ``state`` and that group's timeout (s)."""
        head, _, rest = state.partition(".")
        group = rest.partition(".")[0]
        return f"{head}.{group}", self.run.config.timeouts.of(group)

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
        self._arm_deadline(self.state)
        self._enter_leaf(self.state, "start")
        if self.notify is not None:
            self.notify(reading.t, "start", "", self.state)
        self._entry_failed()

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
        elif (self._confirming and event not in ALWAYS_IMMEDIATE
              and self._waits_for_operator()):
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
        does not accept is rejected (module docstring), never raised to the loop. A
        transition between leaves is taken from the compiled table (``leaf_transitions``)."""
        source = self.state
        change = self._changes.get((source, event))
        if change is not None and event not in self._refused:
            if change.leaf:
                self._take(change)
                return True
            self._leaving(change)
            self.state = change.transition.dest
            self._entered(change)
            self._entry_failed()
            return True
        if event not in self._refused and event in self.machine.events:
            try:
                changed = self.trigger(event)
            except MachineError:
                pass
            else:
                self._entry_failed()
                return changed
        self._rejected(event)
        return False

    def _take(self, change: _Change) -> None:
        """A compiled transition into a leaf resolved at build: what ``_leaving``, the state
        change, ``_entered`` and ``_entry_failed`` do, in that order, with the leaf's
        deadline, spec, plan and prompt taken from ``change`` (a cold entry on a 4 kHz tick
        pays for each frame and look-up it makes). ``_leaving`` does nothing here: a
        compiled transition never ends in a hold."""
        state = self.state = change.dest
        self.pending = None
        self._refused.clear()
        reading = self.reading
        t = reading.t if reading is not None else 0.0
        if change.group != self._group:  # ``_arm_deadline``
            self._group = change.group
            self.deadline = t + change.timeout
        index = change.index
        run = self.run
        run.current = index
        if run.tasks[index].target is None:
            self._start_task(index)
        self._build(state, change.spec, change.plan, change.prompt)
        if self.notify is not None:
            self.notify(t, change.name, change.source, state)
        reason = self._entry_fault or self.unresolved  # ``_entry_failed``
        self._entry_fault = self.unresolved = None
        if reason is not None:
            self.fail(reason)

    def _entry_failed(self) -> None:
        """Fault if the leaf just entered could not start: building it failed (a plugin's
        factory raised), or its task's target could not be resolved from the scene."""
        reason = self._entry_fault or self.unresolved
        self._entry_fault = self.unresolved = None
        if reason is not None:
            self.fail(reason)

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
        return self._confirms[self.run.current]

    def _leaving(self, event_data) -> None:
        if event_data.transition.dest in HOLDS and self.state.startswith("task"):
            self.return_to = self.state

    def timed_out(self) -> bool:
        """Fault because the current phase group outlived its timeout (True when it did)."""
        task = self.run.task
        head, _, rest = self.state.partition(".")
        group = rest.partition(".")[0]
        limit = self.run.config.timeouts.of(group)
        task.outcome = "timed out"
        self.deadline = math.inf
        return self.fail(f"{group} of {head} (sphere {task.task.sphere}) timed out: still in "
                         f"{self.state} after {limit:g} s (timeouts); reset to retry it")

    def _arm_deadline(self, state: str) -> None:
        """A fresh deadline when a task's phase group is entered; none outside tasks."""
        known = self._limits.get(state)
        if known is None:
            if not state.startswith("task"):
                self._group = "" if state in HOLDS else state
                self.deadline = math.inf
                return
            known = self._limit_of(state)  # a leaf whose spec was not resolved at build
        group, limit = known
        if group != self._group:
            self._group = group
            self.deadline = (self.reading.t if self.reading is not None else 0.0) + limit

    def _entered(self, event_data) -> None:
        transition = event_data.transition
        source = transition.source if transition else ""
        self.pending = None
        self._refused.clear()
        self._arm_deadline(self.state)
        self._enter_leaf(self.state, event_data.event.name)
        if self.notify is not None:
            t = self.reading.t if self.reading is not None else 0.0
            self.notify(t, event_data.event.name, source, self.state)

    def _start_task(self, index: int) -> None:
        """Resolve the task's target from the scene estimate, once, when it starts."""
        run = self.run
        context = run.tasks[index]
        if context.target is not None:
            return
        try:
            context.target = resolve(context.task, run.scene.resting())
        except TargetError as error:
            self.unresolved = f"task {index + 1} ({context.task.sphere}): {error}"

    def _enter_leaf(self, state: str, event: str) -> None:
        run = self.run
        known = self._leaves.get(state)
        if known is not None:
            index, spec, plan = known
            run.current = index
            self._start_task(index)
            self._build(state, spec, plan, None)
            return
        if state.startswith("task"):
            head, _, rest = state.partition(".")
            index = int(head[4:]) - 1
            run.current = index
            self._start_task(index)
            group, _, leaf = rest.partition(".")  # not resolved at build (``_leaf_specs``)
            spec = with_overrides(run.registry.get("phase_groups", group).leaf(leaf),
                                  group, run.task.task)
        elif state in HOLDS:
            self.phase = Hold(state, self._hold_prompt(state), run.config.safety.fault_ramp)
            self._show(state, self.phase.spec.prompt)
            return
        else:
            spec = IDLE
        self._build(state, spec, None, None)

    def _build(self, state: str, spec: LeafSpec, plan: Plan | None,
               prompt: str | None) -> None:
        """Build, latch and show the phase of ``state`` (``prompt`` as shown, or None to
        take it from ``spec``); a leaf that cannot start holds, ``_entry_fault`` saying
        why. It is not entered on a sample or handle position that fails the interlock
        (the clutch reference and start point it would latch): a ``reset`` or ``resume`` on
        the very tick whose reading or handle failed would otherwise offset every later
        tick from a non-finite reference."""
        run = self.run
        reading = self.reading
        reason = Interlock.unsound(reading) if reading is not None else None
        reason = reason or Interlock.handle_fault(self.handle)
        if reason is not None:
            self._entry_fault = f"{reason} while {state} was entered"
            self.phase = Hold(state, "", run.config.safety.fault_ramp)
            return
        self._entry_fault = None
        try:
            self.phase = Phase(state, spec, run, reading, self.handle, plan)
        except (PluginFault, RigFault) as exc:
            self._entry_fault = str(exc)
        except Exception as exc:
            self._entry_fault = f"{describe(exc)} while {state} was entered"
        if self._entry_fault is not None:  # hold until the fault is entered, just after
            self.phase = Hold(state, "", run.config.safety.fault_ramp)
            return
        self.phase.latch(run, self.signals, self._view)
        if prompt is None:
            prompt = spec.prompt or state
            if "{" in prompt:  # the fields are formatted only for a prompt that has some
                prompt = prompt.format(**self._prompt_fields())
        self.prompt = prompt  # ``_show``, without its call
        self.console.show(state, prompt, self.screen)

    def _show(self, state: str, prompt: str) -> None:
        """The console's screen: the state, what the operator is asked, the live screen."""
        self.prompt = prompt
        self.console.show(state, prompt, self.screen)

    def _hold_prompt(self, state: str) -> str:
        back = self.return_to or "the start"
        if state == "paused":
            return f"paused in {back}: resume to continue, abort to stop"
        return f"fault: {self.fault_reason}; reset to return to {back}, abort to stop"

    def _prompt_fields(self) -> dict[str, Any]:
        """``sphere`` and ``target`` (µm) of the task's prompts, formatted again only when the
        task's sphere or target changed since the last prompt (most entries share them)."""
        context = self.run.task
        target = context.target
        key = (context.task.sphere, target)
        if self._fields[0] == key:
            return self._fields[1]
        where = (f"({target[0] * 1e6:.3f}, {target[1] * 1e6:.3f}) µm" if target is not None
                 else "its target")
        fields = {"sphere": context.task.sphere, "target": where}
        self._fields = (key, fields)
        return fields


def new_run_context(protocol, rig, registry, piezotube=None) -> RunContext:
    """A run's shared state before its first tick: one context per task of ``protocol``,
    the scene estimate seeded from its map (``rig.scene_estimate``), the actuators' set-points
    at zero, the tick ``dt`` from ``rig.rate``; ``piezotube`` the rig's compensation."""
    return RunContext(
        config=rig, registry=registry,
        tasks=new_task_contexts(protocol.tasks, rig.couplings, rig.scene_estimate.tolerance),
        scene=SceneEstimate.from_map(protocol.scene, rig.scene_estimate),
        setpoints={"nanostage": [0.0] * 3, "piezotube": [0.0] * 3, "motorized": [0.0] * 3},
        dt=1.0 / rig.rate, piezotube=piezotube,
    )


def new_task_contexts(tasks, couplings, tolerance: float) -> list[TaskContext]:
    """One context per task, with the task's coupling parameters (``k_z`` override) and its
    tolerance (m; ``tolerance`` unless the task gives its own)."""
    contexts = []
    for index, task in enumerate(tasks):
        params = couplings
        if getattr(task, "k_z", None) is not None:
            params = couplings.model_copy(update={"k_z": task.k_z})
        contexts.append(TaskContext(index=index, task=task, couplings=params,
                                    tolerance=task.tolerance or tolerance))
    return contexts
