"""Plugins checked before anything ticks: factories dry-built with the arguments
``dualtip.supervisor.hookspecs`` documents.

- Every provided coupling: ``factory(params, axis)``, then ``reset()``, then one call
  ``coupling(signals, dt)`` with fresh ``Signals`` → a finite number, and a ``repr()`` that
  works; on the axes and with the parameters each task's leaves use it with, and an unused
  one with the rig's parameters on each of x, y, z.
- For each task, each leaf of its phase groups (its ``couplings`` overrides applied): its
  detectors, ``factory(spec, run)`` → a callable ``check(reading, signals)``, and its
  automation, ``factory(spec, run, reading)`` → a callable
  ``automation(reading, signals, command, dt)``; a name no plugin provides is an error.
- Every other provided factory (a detector or automation no leaf uses, a rig adapter, an
  estimator) must accept the arguments it will be called with (``inspect.signature``), and
  every phase group must be a ``GroupSpec``.

The ``run`` and ``reading`` handed to them are throwaway ones built like a run's, so a dry
build leaves nothing behind; what earlier phases measure and latch in the task's context
(the tips' free amplitudes ``A0`` and grasp lines) is there, as ``nan``: unknown before the
rig measures it. Anything else provided (and not used) must accept the
arguments it will be called with (``inspect.signature``). Each problem is a
``PluginError`` naming the plugin, the hook, the name and the factory's file and line.
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Callable, Iterator
from typing import Any

from dualtip.supervisor.hookspecs import PROJECT
from dualtip.supervisor.machine.groups import GroupSpec, task_groups
from dualtip.supervisor.machine.hierarchy import new_run_context
from dualtip.supervisor.machine.overrides import with_overrides
from dualtip.supervisor.registry import PluginError, Registry, describe, shown, source_of
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["dry_build"]

TIPS = ("I", "II")

ARGUMENTS = {
    "couplings": ("params", "axis"),
    "detectors": ("spec", "run"),
    "automations": ("spec", "run", "reading"),
    "rig_adapters": ("rig_config", "request"),
    "estimators": ("points", "amplitudes"),
}
"""How each kind's factories are called (positional arguments)."""


class _Check:
    """Collects the problems of one registry's factories."""

    def __init__(self, registry: Registry):
        self.registry = registry
        self.errors: list[PluginError] = []
        self.built: set[tuple] = set()

    def fail(self, kind: str, name: str, problem: str, culprit: Any = None) -> None:
        provided = self.registry.provided[kind][name]
        path, line = source_of(culprit if culprit is not None else provided.factory)
        if path is None:  # a builtin: its plugin's hook gave it
            path, line = provided.hook_at
        self.errors.append(PluginError(
            f"plugin {provided.source!r}: {PROJECT}_{kind} {kind[:-1].replace('_', ' ')} "
            f"{name!r}: {problem}", path=path, line=line))

    def call(self, kind: str, name: str, *arguments: Any) -> tuple[bool, Any]:
        """``factory(*arguments)``: (True, what it built), or (False, None) noted."""
        factory = self.registry.provided[kind][name].factory
        try:
            return True, factory(*arguments)
        except (Exception, SystemExit) as exc:
            shown = ", ".join(ARGUMENTS[kind])
            self.fail(kind, name, f"factory({shown}) raised {describe(exc)}")
            return False, None


def _signature_problem(factory: Callable, count: int) -> str | None:
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):
        return None  # a builtin without a signature: its call will tell
    try:
        signature.bind(*range(count))
    except TypeError as exc:
        return f"cannot be called with {count} argument(s): {exc}"
    return None


def _check_signatures(check: _Check) -> None:
    for kind, arguments in ARGUMENTS.items():
        for name, provided in check.registry.provided[kind].items():
            problem = _signature_problem(provided.factory, len(arguments))
            if problem is not None:
                check.fail(kind, name, f"factory({', '.join(arguments)}) {problem}")
    for name, group in check.registry.provided["phase_groups"].items():
        if not isinstance(group.factory, GroupSpec):
            check.fail("phase_groups", name, f"is a {type(group.factory).__name__}, not a "
                       "dualtip.supervisor.machine.groups.GroupSpec", culprit=group.factory)


def _leaves(loaded, registry: Registry) -> Iterator[tuple[int, str, Any]]:
    """(task index, group name, leaf spec with the task's overrides) of every leaf the
    run may enter."""
    groups = registry.provided["phase_groups"]
    for index, task in enumerate(loaded.protocol.tasks):
        for group_name in task_groups(task):
            group = groups.get(group_name)
            if group is not None and isinstance(group.factory, GroupSpec):
                for spec in group.factory.leaves:
                    yield index, group_name, with_overrides(spec, group_name, task)


def _coupling(check: _Check, name: str, axis: str, params, dt: float) -> None:
    built, coupling = check.call("couplings", name, params, axis)
    if not built:
        return
    reset = getattr(coupling, "reset", None)
    if not callable(reset) or not callable(coupling):
        check.fail("couplings", name, f"built a {type(coupling).__name__}: a coupling is "
                   "callable as coupling(signals, dt) and has reset()")
        return
    try:
        reset()
        force = coupling(Signals(), dt)
        repr(coupling)
    except (Exception, SystemExit) as exc:
        check.fail("couplings", name, f"its coupling raised {describe(exc)} on reset(), a "
                   "first call (signals, dt) or repr()", culprit=coupling)
        return
    if not _finite_number(force):
        check.fail("couplings", name, f"its coupling returned {shown(force)} on a first call: "
                   "a force is a finite number (N)", culprit=coupling)


def _named(check: _Check, run: RunContext, group: str, spec) -> Iterator[tuple[str, str]]:
    """(kind, name) of what leaf ``spec`` of ``group`` uses and some plugin provides; a name
    nobody provides is noted (a task's own ``couplings`` names are checked with their
    protocol line by ``validate.coupling_errors``)."""
    feedback = getattr(run.task.task, "feedback", "")
    overridden = set(run.task.task.couplings.values())
    named = [("couplings", pattern.format(feedback=feedback)) for _, pattern in spec.couplings]
    named += [("detectors", name) for name in spec.detectors]
    named += [("automations", spec.automation)] if spec.automation else []
    for kind, name in named:
        if name in check.registry.provided[kind]:
            yield kind, name
        elif not (kind == "couplings" and name in overridden):
            provider = check.registry.provided["phase_groups"][group]
            path, line = provider.hook_at
            check.errors.append(PluginError(
                f"plugin {provider.source!r}: {PROJECT}_phase_groups group {group!r} leaf "
                f"{spec.name!r} uses the {kind[:-1]} {name!r}, which no plugin provides "
                "(disabled?)", path=path, line=line))


def _finite_number(value: Any) -> bool:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(float(value))
    except (OverflowError, ValueError, TypeError):
        return False


def _leaf(check: _Check, run: RunContext, group: str, spec) -> None:
    usable = set(_named(check, run, group, spec))
    feedback = getattr(run.task.task, "feedback", "")
    for axis, pattern in spec.couplings:
        name = pattern.format(feedback=feedback)
        key = (name, axis, id(run.task.couplings))
        if ("couplings", name) in usable and key not in check.built:
            check.built.add(key)
            _coupling(check, name, axis, run.task.couplings, run.dt)
    for name in spec.detectors:
        if ("detectors", name) in usable:
            built, detector = check.call("detectors", name, spec, run)
            if built and not callable(detector):
                check.fail("detectors", name, f"built a {type(detector).__name__}, not a "
                           "callable check(reading, signals)")
    name = spec.automation
    if ("automations", name) in usable:
        built, automation = check.call("automations", name, spec, run, Reading())
        if built and not callable(automation):
            check.fail("automations", name, f"built a {type(automation).__name__}, not a "
                       "callable automation(reading, signals, command, dt)")


def dry_build(loaded, registry: Registry) -> list[PluginError]:
    """Every problem with the factories ``loaded`` (a ``Loaded`` protocol) will use, and with
    the signatures of every provided factory; ``[]`` when all is well."""
    check = _Check(registry)
    _check_signatures(check)
    if check.errors:
        return check.errors
    rig = loaded.rig
    run = new_run_context(loaded.protocol, rig, registry)
    for task in run.tasks:
        task.target = run.scene.centre(task.task.sphere)
        for tip in TIPS:
            task.free_amplitude[tip] = task.grasp_line[tip] = math.nan
            task.frames[tip] = (math.nan, math.nan)
    for index, group, spec in _leaves(loaded, registry):
        run.current = index
        _leaf(check, run, group, spec)
    used = {name for name, *_ in check.built}
    for name in registry.names("couplings"):
        if name not in used:
            for axis in "xyz":
                _coupling(check, name, axis, rig.couplings, run.dt)
    return list({str(error): error for error in check.errors}.values())
