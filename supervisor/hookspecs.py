"""The one contract for dualtip plugins: every hook a plugin may implement.

Plugins are found through the entry-point group ``dualtip`` (built-ins register the same
way) or loaded with ``--plugin MODULE`` (or ``--plugin PATH.py``). Providing hooks return
a mapping of *names* to factories; all plugins' mappings are merged and a name given twice
is an error. Observer hooks are called at phase boundaries, never per tick; one that
raises is dropped (with a warning) and the run goes on.

Before anything ticks (and at ``dualtip validate``) every factory is checked against the
calls documented here (``dualtip.supervisor.plugin_checks``): couplings are dry-built and
called once; the detectors and automations a protocol's phases use are built with a
throwaway ``RunContext`` in which what earlier phases latch (free amplitudes, grasp lines)
is ``nan``, so a factory must not fail on a value not yet measured.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import pluggy

__all__ = ["PROJECT", "hookimpl", "hookspec"]

PROJECT = "dualtip"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


# -- providing: called once when the registry is built; all results are merged ----------


@hookspec
def dualtip_couplings() -> Mapping[str, Callable[..., Any]]:
    """Feedback laws by name.

    Each factory is called as ``factory(params, axis)`` with the rig's coupling parameters
    (``dualtip.supervisor.inputs.rig_config.Couplings``, possibly overridden per task) and returns
    a coupling:
    a callable ``coupling(signals, dt) -> float`` (force on ``axis``, N, finite) with
    ``reset()`` and a ``__repr__``. ``axis`` is ``"x"``, ``"y"`` or ``"z"``.
    """


@hookspec
def dualtip_detectors() -> Mapping[str, Callable[..., Any]]:
    """Event sources by name, as a leaf's ``detectors`` name them.

    Each factory is called as ``factory(spec, run)`` when the leaf is entered (``spec`` a
    ``dualtip.supervisor.machine.groups.LeafSpec``, ``run`` the
    ``dualtip.supervisor.tick.context.RunContext``) and returns ``check(reading, signals)``,
    called every tick of that leaf: the name of the event to fire, or None. Example: a
    capacitive contact sensor that fires ``contact``.
    """


@hookspec
def dualtip_automations() -> Mapping[str, Callable[..., Any]]:
    """Motions the supervisor performs itself, by name (a leaf's ``automation``).

    Each factory is called as ``factory(spec, run, reading)`` when the leaf is entered and
    returns ``automation(reading, signals, command, dt)``, called every tick: it writes the
    leaf actuator's set-point (m) into ``command.setpoint`` and returns an event name or
    None. It may drive another actuator on a tick by setting ``command.actuator`` (the
    ``calibrate`` leaf alternates the piezotube and the nanostage). Shared motions:
    ``dualtip.supervisor.tick.motion``.
    """


@hookspec
def dualtip_phase_groups() -> Mapping[str, Any]:
    """Phase groups by name: ``dualtip.supervisor.machine.groups.GroupSpec`` values.

    A task kind expands to a sequence of group names (``TASK_GROUPS``: ``pick_place`` is
    coarse → alignI → alignII → grasp → pickplace → release, with ``survey`` after coarse
    for a sphere placed into a pocket: ``task_groups``); each group's leaves name the
    actuator, photodiode, couplings, detectors and automation of that state. To replace a
    built-in group, disable the built-in plugin ``phases`` and provide every group.
    """


@hookspec
def dualtip_rig_adapters() -> Mapping[str, Callable[..., Any]]:
    """Rig adapters by name (``--rig NAME[:ARG]``).

    Each factory is called as ``factory(rig_config, request)`` with a
    ``dualtip.supervisor.registry.SetupRequest`` and returns a
    ``dualtip.supervisor.rig.Setup`` — or, for an adapter that knows the ground truth (a
    simulator), the pair ``(setup, evaluator)``.

    The ``Setup`` is what the supervisor and the operator are handed, and carries no truth:
    nothing reachable from it may hold the simulated world. The ``evaluator`` (a
    ``dualtip.supervisor.rig.Evaluator``: ``report(context)`` gives a task's truth fields)
    goes to ``Run.evaluator``, read only by the run summary and the benchmarks (at the end,
    or by a benchmark's observer between ticks); nothing in the loop calls it. Adapters
    without truth (``replay``, ``null``, real hardware) return the ``Setup`` alone, and
    their summaries have no truth fields.

    A factory may have a ``validate(rig_config, request)`` attribute that checks the request
    without building anything (no hardware touched) and raises ``InputError``; ``dualtip
    validate`` and ``dualtip run`` call it first (the ``sim`` adapter validates ``sim.yaml``
    there).

    A *device adapter* (``dualtip.supervisor.devices.DeviceAdapter``: ``omega``, ``pi``,
    ``daq``, ``terminal``) serves some of the rig's roles only: its ``parts(rig_config,
    request)`` returns a ``dualtip.supervisor.rig.Parts``, and the composite adapter ``rig``
    assembles a ``Setup`` from several (``--rig omega+sim``, or rig.yaml's ``hardware:``).
    """


@hookspec
def dualtip_estimators() -> Mapping[str, Callable[..., Any]]:
    """Guide estimators by name: ``fit(points, amplitudes, **known) -> GuideFit``.

    ``known`` is what the supervisor knows besides the points: ``nominal_radius`` (m, the
    scene's), ``tip_height`` (m, measured at the substrate detection) and ``curve`` (the
    tip's identified ``dualtip.supervisor.estimation.amplitude.AmplitudeCurve``, or None:
    ``curve.gap(amplitudes)`` gives the gaps the amplitudes mean), ``times`` (s, when each
    point was taken), ``radius_sigma`` (m, the scene radius's σ), ``drift_rate`` (m/√s, the
    sample's random walk), ``height_sigma`` (m, the tip height's σ) and ``creep`` (m/s per
    axis, the piezotube's; 0 for Tip I). An
    estimator takes what it uses as keyword arguments and must accept the others
    (``**known``).
    """


# -- observing: called at phase boundaries; results are ignored --------------------------


@hookspec
def dualtip_run_started(protocol: Any, config: Any) -> None:
    """A run is about to tick for the first time."""


@hookspec
def dualtip_state_entered(state: str, event: str, t: float) -> None:
    """The machine entered leaf ``state`` on ``event`` at time ``t`` (s)."""


@hookspec
def dualtip_event_rejected(event: str, state: str, t: float) -> None:
    """``event`` was fired at time ``t`` (s) in ``state``, which does not accept it; the
    state is kept and the run records ``invalid:<event>``. Called once per event and visit
    of a state."""


@hookspec
def dualtip_run_finished(summary: Mapping[str, Any]) -> None:
    """The run ended; ``summary`` is what ``dualtip run --json`` prints."""
