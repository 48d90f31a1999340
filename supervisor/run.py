"""Assembling a run: protocol → registry → rig adapter → machine → loop → summary."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dualtip.supervisor.estimation.hysteresis import CompensatedRig, compensated
from dualtip.supervisor.inputs.protocol import Loaded, read_protocol
from dualtip.supervisor.inputs.rig_config import OverridesAt, RigConfig
from dualtip.supervisor.inputs.validate import (
    check_request,
    estimator_errors,
    plugin_errors,
    plugin_sources,
    registry_errors,
)
from dualtip.supervisor.inputs.yaml_lines import InputError, InputErrors, locate
from dualtip.supervisor.machine.hierarchy import INVALID, Supervisor, new_run_context
from dualtip.supervisor.plugin_checks import dry_build
from dualtip.supervisor.registry import (
    PluginError,
    Registry,
    SetupRequest,
    UnknownPlugin,
    build_registry,
)
from dualtip.supervisor.rig import (
    Clock,
    Console,
    Evaluator,
    Haptic,
    Rig,
    Setup,
    split_built,
)
from dualtip.supervisor.tick.loop import Loop
from dualtip.supervisor.tick.signals import Signals
from dualtip.supervisor.tick.threads import import_fits

__all__ = [
    "UNFINISHED",
    "Checked",
    "Run",
    "RunOptions",
    "adapter_name",
    "check",
    "load_checked",
    "prepare",
    "setup_request",
    "summarise",
]

UNFINISHED = ("misplaced", "untouched")
"""Outcomes of a task that ended without doing what it was to: beyond its tolerance (the
evaluator's verdict), or a push that felt no touch within its overtravel (the supervisor's
own)."""


@dataclass(slots=True)
class RunOptions:
    """What ``dualtip run`` was asked for."""

    protocol: Path
    config: Path | None = None
    sim: Path | None = None
    seed: int | None = None
    rig: str = "sim"
    plugins: tuple[str, ...] = ()
    disabled: tuple[str, ...] = ()
    feedback: str | None = None
    max_time: float = 900.0
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(slots=True)
class Run:
    """A prepared run: everything wired, nothing ticked yet.

    ``evaluator`` is the rig adapter's ground truth when it has one (the simulator): only
    `summarise` and the benchmarks read it; nothing the loop holds reaches it.
    """

    loaded: Loaded
    registry: Registry
    setup: Setup
    supervisor: Supervisor
    loop: Loop
    seed: int
    adapter: str
    events: list[tuple[float, str, str, str]]
    event_observers: list[Callable[[float, str, str, str], None]] = field(default_factory=list)
    evaluator: Evaluator | None = None
    started: float = field(default_factory=time.time)


def _split(built: Any, name: str) -> tuple[Setup, Evaluator | None]:
    """A rig adapter's result: a ``Setup``, or ``(Setup, Evaluator)``."""
    setup, evaluator = split_built(built)
    if not isinstance(setup, Setup):
        raise PluginError(f"rig adapter {name!r} gave a {type(setup).__name__}, not a Setup")
    if evaluator is not None and not isinstance(evaluator, Evaluator):
        raise PluginError(f"rig adapter {name!r} gave an evaluator without report(context)")
    return setup, evaluator


def _check_setup(setup: Setup, name: str) -> None:
    for part, protocol in (("rig", Rig), ("haptic", Haptic), ("console", Console),
                           ("clock", Clock)):
        if not isinstance(getattr(setup, part), protocol):
            raise PluginError(
                f"rig adapter {name!r} gave a {part} that is not a {protocol.__name__}")


def adapter_name(rig: str) -> tuple[str, str | None]:
    """``--rig NAME[:ARG]`` → ``(NAME, ARG)``; a chain ``A+B…`` is the composite adapter
    ``rig`` with the chain as its argument."""
    name, _, argument = rig.partition(":")
    if "+" in name:
        return "rig", rig
    return name, argument or None


def setup_request(loaded: Loaded, options: RunOptions, seed: int,
                  registry: Registry | None = None) -> tuple[str, SetupRequest]:
    """The rig adapter's name and what it is asked to build (``--rig NAME[:ARG]``); the
    ``registry`` is passed on (the composite adapter finds its members there)."""
    protocol = loaded.protocol
    adapter, argument = adapter_name(options.rig)
    extra = {} if registry is None else {"registry": registry}
    request = SetupRequest(
        sim_path=loaded.sim_path, scene=protocol.scene, seed=seed, argument=argument,
        options={"sim_overrides": protocol.sim_overrides, "tasks": protocol.tasks,
                 "sim_overrides_at": OverridesAt(loaded.path, loaded.lines, ("sim_overrides",)),
                 **extra, **options.extra},
    )
    return adapter, request


@dataclass(slots=True)
class Checked:
    """A protocol read and its plugins loaded, with every error found on the way."""

    loaded: Loaded
    registry: Registry | None
    errors: list[Exception]


def check(options: RunOptions) -> Checked:
    """Read the protocol (``--feedback`` applied), load its plugins and check every name and
    every factory it will use (``dualtip.supervisor.plugin_checks``), collecting the errors
    of each step (raising only for a protocol or rig schema error, before any plugin code
    is imported)."""
    loaded, errors = read_protocol(options.protocol, rig_path=options.config,
                                   sim_path=options.sim)
    protocol = loaded.protocol
    if options.feedback:
        tasks = [t.model_copy(update={"feedback": options.feedback})
                 if t.kind == "pick_place" else t for t in protocol.tasks]
        protocol = protocol.model_copy(update={"tasks": tasks})
        loaded = loaded.model_copy(update={"protocol": protocol})
    missing = plugin_errors(loaded, options.plugins)
    registry = None
    disabled = protocol.disabled_plugins
    if not missing:
        try:
            registry = build_registry((*plugin_sources(loaded), *options.plugins),
                                      disable=(*disabled, *options.disabled))
        except UnknownPlugin as exc:
            if exc.name not in disabled:
                raise
            where = locate(("plugins", "disable", disabled.index(exc.name)), loaded.lines)
            errors.append(InputError(loaded.path, where.line, where.key, str(exc)))
        except PluginError as exc:
            errors.append(exc)
    if registry is not None:
        errors.extend([*registry_errors(loaded, registry), *estimator_errors(loaded, registry)])
    if registry is not None and not errors:  # factories are built only for a possible plan
        errors.extend(dry_build(loaded, registry))
    return Checked(loaded, registry, [*errors, *missing])


def load_checked(options: RunOptions) -> tuple[Loaded, Registry]:
    """The protocol and its plugins, every name and factory checked (``check``); raises
    ``InputErrors`` with every error found."""
    checked = check(options)
    if checked.errors:
        raise InputErrors(checked.errors)
    return checked.loaded, checked.registry


def prepare(options: RunOptions, *, observers: tuple[Callable, ...] = ()) -> Run:
    """Load and validate everything (raising ``InputError``/``PluginError``), wire the run;
    the fits' SciPy is imported here, so that no tick imports it
    (``dualtip.supervisor.tick.threads``)."""
    loaded, registry = load_checked(options)
    import_fits()
    protocol = loaded.protocol
    seed = protocol.seed if options.seed is None else options.seed
    adapter, request = setup_request(loaded, options, seed, registry)
    factory = registry.get("rig_adapters", adapter)
    check_request(factory, loaded.rig, request)
    setup, evaluator = _split(factory(loaded.rig, request), adapter)
    try:
        _check_setup(setup, adapter)
    except PluginError:
        close = getattr(setup, "close", None)
        if close is not None:
            close()
        raise
    setup.rig = compensated(setup.rig, loaded.rig)
    rig: RigConfig = loaded.rig
    run = new_run_context(
        protocol, rig, registry,
        piezotube=setup.rig.inverse if isinstance(setup.rig, CompensatedRig) else None)
    events: list[tuple[float, str, str, str]] = []
    event_observers: list[Callable[[float, str, str, str], None]] = []

    entered = registry.manager.hook.dualtip_state_entered
    """The hook's caller (its implementations change, an observer that raises is dropped;
    the caller does not): an entry without observers skips ``observe`` (≈ 10 µs of a cold
    4 kHz entry)."""

    def notify(t: float, event: str, source: str, dest: str) -> None:
        events.append((t, event, source, dest))
        for observe in event_observers:
            observe(t, event, source, dest)
        if entered.get_hookimpls():
            registry.observe("dualtip_state_entered", state=dest, event=event, t=t)

    def reject(t: float, event: str, state: str) -> None:
        record = (t, f"{INVALID}{event}", state, state)
        events.append(record)
        for observe in event_observers:
            observe(*record)
        registry.observe("dualtip_event_rejected", event=event, state=state, t=t)

    supervisor = Supervisor(run, setup.console, Signals(), notify, reject)
    max_time = options.max_time if setup.duration is None else min(options.max_time,
                                                                  setup.duration)
    loop = Loop(setup, supervisor, rate=rig.rate, observers=observers, max_time=max_time,
                max_overruns=rig.safety.max_overruns)
    return Run(loaded, registry, setup, supervisor, loop, seed, adapter, events,
               event_observers, evaluator)


def _estimate(run: Run, context) -> dict[str, Any]:
    """The supervisor's side of a task's summary: its resolved target and tolerance, and the
    scene estimate of its sphere at the end of the run."""
    sup = run.supervisor
    scene = sup.run.scene
    sphere = context.task.sphere
    reading = sup.reading
    stage = reading.nanostage if reading is not None else None
    estimate = scene.report(sphere, run.loop.stats.sim_time_s, stage)
    return {
        "target_m": None if context.target is None else list(context.target),
        "tolerance_nm": context.tolerance * 1e9,
        "estimate_m": estimate["centre_m"],
        "estimate_sigma_m": estimate["sigma_m"],
        "estimate_radius_m": estimate["radius_m"],
        "estimate_source": estimate["source"],
    }


def _unfinished(tasks: list[dict], outcome: str) -> str:
    """``"misplaced: s1 (212 nm from its target, tolerance 150 nm), …"`` for the tasks of
    ``outcome``; an ``untouched`` push says what it felt first (its ``reason``)."""
    return f"{outcome}: " + ", ".join(
        f"{t['sphere']} ({t['reason'] + '; ' if 'reason' in t else ''}"
        f"{_nm(t.get('error_nm'))} from its target, tolerance {t['tolerance_nm']:.0f} nm)"
        for t in tasks if t["outcome"] == outcome)


def _nm(value: float | None) -> str:
    return "no true target" if value is None else f"{value:.0f} nm"


def summarise(run: Run) -> dict[str, Any]:
    """The run summary ``dualtip run --json`` prints (see README); the truth fields of each
    task (``final_m``, ``error_nm``, ``alignment`` …) come from the run's evaluator, and are
    absent without one (a replay, the null rig)."""
    sup, stats = run.supervisor, run.loop.stats
    final = sup.state
    tasks = []
    evaluator = run.evaluator
    for context in sup.run.tasks:
        entry: dict[str, Any] = {
            "sphere": context.task.sphere,
            "kind": context.task.kind,
            "outcome": context.outcome or "failed",
            **_estimate(run, context),
        }
        if hasattr(context.task, "feedback"):
            entry["feedback"] = context.task.feedback
        if "push_untouched" in context.notes:
            entry["reason"] = context.notes["push_untouched"]
        if evaluator is not None:
            entry.update(evaluator.report(context))
        tasks.append(entry)
    unfinished = [t for t in tasks if t["outcome"] in UNFINISHED]
    summary: dict[str, Any] = {
        "ok": final == "done" and not unfinished,
        "final_state": final,
        "protocol": run.loaded.protocol.name,
        "seed": run.seed,
        "sim_time_s": round(stats.sim_time_s, 6),
        "wall_time_s": round(stats.wall_time_s, 6),
        "ticks": stats.ticks,
        "overruns": stats.overruns,
        "last_force_N": list(stats.last_force_N),
        "tasks": tasks,
        "clamps": dict(run.loop.safety.reports),
    }
    if sup.rejected:
        summary["invalid_events"] = [{"state": state, "event": event, "count": count}
                                     for (state, event), count in sup.rejected.items()]
    if sup.run.calibration:
        summary["calibration"] = sup.run.calibration
    if sup.faults:
        summary["faults"] = [{"t_s": round(t, 6), "reason": why} for t, why in sup.faults]
    if final == "fault":
        summary["fault"] = sup.fault_reason or "fault"
    ending = run.loop.ending
    if ending is not None:
        summary["reason"] = ending
    elif final == "failed":
        summary["reason"] = "aborted by the operator"
    elif final == "done" and unfinished:
        summary["reason"] = "; ".join(_unfinished(unfinished, outcome) for outcome in UNFINISHED
                                      if any(t["outcome"] == outcome for t in unfinished))
    return summary
