"""Assembling a run: protocol → registry → rig adapter → machine → loop → summary."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dualtip.supervisor.estimation.hysteresis import compensated
from dualtip.supervisor.estimation.scene import SceneEstimate
from dualtip.supervisor.inputs.protocol import Loaded, load_protocol
from dualtip.supervisor.inputs.rig_config import OverridesAt, RigConfig
from dualtip.supervisor.inputs.validate import (
    PlanError,
    check_request,
    coupling_errors,
    plugin_errors,
)
from dualtip.supervisor.machine.hierarchy import Supervisor, new_task_contexts
from dualtip.supervisor.registry import PluginError, Registry, SetupRequest, build_registry
from dualtip.supervisor.rig import Clock, Console, Haptic, Rig, Setup
from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.loop import Loop
from dualtip.supervisor.tick.signals import Signals

__all__ = ["Run", "RunOptions", "load_checked", "prepare", "setup_request", "summarise"]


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
    """A prepared run: everything wired, nothing ticked yet."""

    loaded: Loaded
    registry: Registry
    setup: Setup
    supervisor: Supervisor
    loop: Loop
    seed: int
    adapter: str
    events: list[tuple[float, str, str, str]]
    event_observers: list[Callable[[float, str, str, str], None]] = field(default_factory=list)
    started: float = field(default_factory=time.time)


def _check_setup(setup: Setup, name: str) -> None:
    for part, protocol in (("rig", Rig), ("haptic", Haptic), ("console", Console),
                           ("clock", Clock)):
        if not isinstance(getattr(setup, part), protocol):
            raise PluginError(
                f"rig adapter {name!r} gave a {part} that is not a {protocol.__name__}")


def setup_request(loaded: Loaded, options: RunOptions, seed: int) -> tuple[str, SetupRequest]:
    """The rig adapter's name and what it is asked to build (``--rig NAME[:ARG]``)."""
    protocol = loaded.protocol
    adapter, _, argument = options.rig.partition(":")
    request = SetupRequest(
        sim_path=loaded.sim_path, scene=protocol.scene, seed=seed, argument=argument or None,
        options={"sim_overrides": protocol.sim_overrides, "tasks": protocol.tasks,
                 "sim_overrides_at": OverridesAt(loaded.path, loaded.lines, ("sim_overrides",)),
                 **options.extra},
    )
    return adapter, request


def load_checked(options: RunOptions) -> tuple[Loaded, Registry]:
    """The protocol (``--feedback`` applied) and the plugins, with every name checked."""
    loaded = load_protocol(options.protocol, rig_path=options.config, sim_path=options.sim)
    protocol = loaded.protocol
    if options.feedback:
        tasks = [t.model_copy(update={"feedback": options.feedback})
                 if t.kind == "pick_place" else t for t in protocol.tasks]
        protocol = protocol.model_copy(update={"tasks": tasks})
        loaded = loaded.model_copy(update={"protocol": protocol})
    missing = plugin_errors(loaded)
    if missing:
        raise PlanError(missing)
    registry = build_registry((*protocol.plugin_modules, *options.plugins),
                              disable=(*protocol.disabled_plugins, *options.disabled))
    errors = coupling_errors(loaded, registry)
    if errors:
        raise PlanError(errors)
    return loaded, registry


def prepare(options: RunOptions, *, observers: tuple[Callable, ...] = ()) -> Run:
    """Load and validate everything (raising ``InputError``/``PluginError``), wire the run."""
    loaded, registry = load_checked(options)
    protocol = loaded.protocol
    seed = protocol.seed if options.seed is None else options.seed
    adapter, request = setup_request(loaded, options, seed)
    factory = registry.get("rig_adapters", adapter)
    check_request(factory, loaded.rig, request)
    setup = factory(loaded.rig, request)
    _check_setup(setup, adapter)
    setup.rig = compensated(setup.rig, loaded.rig)
    rig: RigConfig = loaded.rig
    contexts = new_task_contexts(protocol.tasks, rig.couplings, rig.scene_estimate.tolerance)
    run = RunContext(
        config=rig, registry=registry, tasks=contexts,
        scene=SceneEstimate.from_map(protocol.scene, rig.scene_estimate),
        setpoints={"nanostage": [0.0] * 3, "piezotube": [0.0] * 3, "motorized": [0.0] * 3},
    )
    events: list[tuple[float, str, str, str]] = []
    event_observers: list[Callable[[float, str, str, str], None]] = []
    hook = registry.manager.hook

    def notify(t: float, event: str, source: str, dest: str) -> None:
        events.append((t, event, source, dest))
        for observe in event_observers:
            observe(t, event, source, dest)
        hook.dualtip_state_entered(state=dest, event=event, t=t)

    supervisor = Supervisor(run, setup.console, Signals(), notify)
    max_time = options.max_time if setup.duration is None else min(options.max_time,
                                                                  setup.duration)
    loop = Loop(setup, supervisor, rate=rig.rate, observers=observers, max_time=max_time,
                max_overruns=rig.safety.max_overruns)
    return Run(loaded, registry, setup, supervisor, loop, seed, adapter, events,
               event_observers)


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


def _nm(value: float | None) -> str:
    return "no true target" if value is None else f"{value:.0f} nm"


def summarise(run: Run) -> dict[str, Any]:
    """The run summary ``dualtip run --json`` prints (see README)."""
    sup, stats = run.supervisor, run.loop.stats
    final = sup.state
    tasks = []
    truth = run.setup.truth
    for context in sup.run.tasks:
        entry: dict[str, Any] = {
            "sphere": context.task.sphere,
            "kind": context.task.kind,
            "outcome": context.outcome or "failed",
            **_estimate(run, context),
        }
        if hasattr(context.task, "feedback"):
            entry["feedback"] = context.task.feedback
        if truth is not None and hasattr(truth, "report"):
            entry.update(truth.report(context))
        tasks.append(entry)
    summary: dict[str, Any] = {
        "ok": final == "done" and all(t["outcome"] != "misplaced" for t in tasks),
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
    if sup.faults:
        summary["faults"] = [{"t_s": round(t, 6), "reason": why} for t, why in sup.faults]
    misplaced = [t for t in tasks if t["outcome"] == "misplaced"]
    if final == "fault":
        summary["fault"] = sup.fault_reason or "fault"
    elif final == "done" and misplaced:
        summary["reason"] = "misplaced: " + ", ".join(
            f"{t['sphere']} ({_nm(t.get('error_nm'))} from its target, tolerance "
            f"{t['tolerance_nm']:.0f} nm)" for t in misplaced)
    elif final != "done" and not math.isnan(stats.sim_time_s):
        summary["reason"] = ("time limit reached" if final not in ("failed",)
                             else "aborted by the operator")
    return summary
