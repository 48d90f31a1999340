"""The composite rig adapter ``rig``: one ``Setup`` assembled from the adapters serving each
role (``dualtip.supervisor.rig.ROLES``).

Which adapter serves which role comes from either

- a chain, ``--rig omega+sim`` (also written ``--rig rig:omega+sim``): each role goes to the
  first adapter in the chain that serves it — a device adapter serves the roles it declares,
  any other adapter (``sim``, ``replay``, ``null``, a lab's) serves every role; or
- rig.yaml's ``hardware.roles`` (``--rig rig``): role → adapter ``NAME[:ARG]``.

A role no adapter serves is an error, except ``console`` (the terminal, ``terminal``) and
``clock`` (a wall clock). Each adapter named is built once, in the order given; the devices
stamp their samples with the loop's clock and report faults to one shared latch. When any
part is real hardware the run keeps wall-clock time: a simulated rig's virtual clock is
paced by the wall (``PacedClock``). A part with a dead-man (``Parts.engaged``) pauses the run
while it is released (``DeadmanConsole``). Every device is closed once, on every exit path
(``Guard``); if building fails half-way, what was opened is closed before the error. The
evaluator of the adapter serving the photodiodes (the simulator's truth), if it has one, is
returned beside the ``Setup``, never in it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from dualtip.plugins.composite.clock import PacedClock, SharedClock
from dualtip.plugins.composite.console import DeadmanConsole
from dualtip.plugins.composite.guard import Guard
from dualtip.supervisor.devices import DeviceFaults
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.registry import PluginError, Registry, SetupRequest, build_registry
from dualtip.supervisor.rig import (
    ACTUATORS,
    ROLES,
    Evaluator,
    Parts,
    Reading,
    Rig,
    Setup,
    split_built,
)

__all__ = ["CompositeRig", "Member", "assemble", "plan"]

RIG_ROLES = ("photodiodes", "nanostage", "motorized", "piezotube")
DEFAULTS = {"console": "terminal"}
"""Roles served by default when no adapter named serves them (``clock``: a wall clock)."""


@dataclasses.dataclass(frozen=True, slots=True)
class Member:
    """One adapter of the composite: ``spec`` as written (``NAME[:ARG]``)."""

    spec: str
    name: str
    argument: str | None
    factory: Callable[..., Any]

    def serves(self, rig: RigConfig) -> frozenset[str]:
        """The roles this adapter can serve: a device adapter's own, else all of them."""
        if hasattr(self.factory, "parts"):
            return frozenset(self.factory.roles(rig))
        return frozenset(ROLES)


def _registry(request: SetupRequest) -> Registry:
    registry = request.options.get("registry")
    return build_registry() if registry is None else registry


def _member(spec: str, registry: Registry) -> Member:
    name, _, argument = spec.strip().partition(":")
    if name == "rig":
        raise PluginError("the rig adapter cannot be one of its own members")
    return Member(spec.strip(), name, argument or None, registry.get("rig_adapters", name))


def plan(rig: RigConfig, request: SetupRequest) -> tuple[dict[str, str], dict[str, Member]]:
    """Which member serves each role (``role → spec``) and the members by spec.

    Raises ``PluginError`` for an unknown adapter, a role no member serves, a member
    given a role it does not serve, and a chain member left with nothing to serve.
    """
    registry = _registry(request)
    members: dict[str, Member] = {}
    roles: dict[str, str] = {}
    if request.argument:
        specs = request.argument.split("+")
        if any(not spec.strip() for spec in specs):
            raise PluginError(f"rig chain {request.argument!r} has an empty member "
                              "(write NAME+NAME…, e.g. omega+sim)")
        for spec in specs:
            member = _member(spec, registry)
            members[member.spec] = member
            gained = [role for role in ROLES if role in member.serves(rig) and role not in roles]
            if not gained:
                raise PluginError(f"rig chain {request.argument!r}: {member.spec!r} serves no "
                                  "role left by the adapters before it")
            roles.update(dict.fromkeys(gained, member.spec))
    elif rig.hardware is not None:
        for role, spec in rig.hardware.roles.items():
            member = members.get(spec.strip()) or _member(spec, registry)
            if role not in member.serves(rig):
                served = ", ".join(sorted(member.serves(rig)))
                raise PluginError(f"rig.yaml hardware.roles.{role}: {member.name!r} does not "
                                  f"serve the {role} role (it serves {served})")
            members[member.spec] = member
            roles[role] = member.spec
    else:
        raise PluginError("the rig adapter needs rig.yaml's hardware: section (docs/hardware.md) "
                          "or a chain of adapters, e.g. --rig omega+sim")
    for role, spec in DEFAULTS.items():
        if role not in roles:
            member = _member(spec, registry)
            members.setdefault(member.spec, member)
            roles[role] = member.spec
    missing = [role for role in ROLES if role not in roles and role != "clock"]
    if missing:
        raise PluginError(f"no adapter serves the {', '.join(missing)} role"
                          f"{'s' if len(missing) > 1 else ''}: name one that does (e.g. add "
                          "+sim to the chain, or a role in rig.yaml's hardware.roles)")
    return roles, members


def check(rig: RigConfig, request: SetupRequest) -> None:
    """``validate``: the plan, and each member's own ``validate`` (nothing is opened)."""
    _, members = plan(rig, request)
    for member in members.values():
        validate = getattr(member.factory, "validate", None)
        if validate is not None:
            validate(rig, dataclasses.replace(request, argument=member.argument))


@dataclasses.dataclass(slots=True)
class _Built:
    parts: Parts
    evaluator: Evaluator | None = None
    duration: float | None = None


def _build(member: Member, rig: RigConfig, request: SetupRequest) -> _Built:
    if hasattr(member.factory, "parts"):
        return _Built(member.factory.parts(rig, request))
    setup, evaluator = split_built(member.factory(rig, request))
    whole = Parts(roles=frozenset(ROLES), rig=setup.rig, haptic=setup.haptic,
                  console=setup.console, clock=setup.clock, realtime=setup.clock.realtime,
                  close=setup.close)
    return _Built(whole, evaluator, setup.duration)


def assemble(rig: RigConfig, request: SetupRequest) -> Setup | tuple[Setup, Evaluator]:
    """The ``rig`` adapter's factory (see the module docstring)."""
    roles, members = plan(rig, request)
    shared, faults, guard = SharedClock(), DeviceFaults(), Guard()
    options = {**request.options, "clock": shared, "faults": faults}
    built: dict[str, _Built] = {}
    try:
        for spec, member in members.items():
            sub = dataclasses.replace(request, argument=member.argument, options=options)
            built[spec] = _build(member, rig, sub)
            guard.add(built[spec].parts.close)
        return _setup(rig, roles, built, shared, faults, guard,
                      request.options.get("wall_clock"))
    except BaseException:
        guard.close()
        raise


def _served(built: dict[str, _Built], roles: dict[str, str], role: str, part: str):
    parts = built[roles[role]].parts
    value = getattr(parts, part)
    if value is None or role not in parts.roles:
        raise PluginError(f"rig adapter {roles[role]!r} was to serve the {role} role but "
                          f"gave no {part}")
    return value


def _setup(rig: RigConfig, roles: dict[str, str], built: dict[str, _Built],
           shared: SharedClock, faults: DeviceFaults, guard: Guard,
           wall) -> Setup | tuple[Setup, Evaluator]:
    sources = {role: _served(built, roles, role, "rig") for role in RIG_ROLES}
    composite = CompositeRig(sources, faults, rig)
    composite.devices = {role: built[spec].parts.identity[role] for role, spec in roles.items()
                         if role in built[spec].parts.identity}
    haptic = _served(built, roles, "haptic", "haptic")
    console = _served(built, roles, "console", "console")
    dead_men = [b.parts.engaged for b in built.values() if b.parts.engaged is not None]
    if dead_men:
        console = DeadmanConsole(console, dead_men[0] if len(dead_men) == 1 else
                                 (lambda: all(engaged() for engaged in dead_men)))
    realtime = any(b.parts.realtime for b in built.values())
    if wall is None and realtime:
        from dualtip.supervisor.tick.loop import WallClock

        wall = WallClock()
    clock = _served(built, roles, "clock", "clock") if "clock" in roles else wall
    if clock is None:
        raise PluginError("no adapter serves the clock role")
    if realtime and clock is not wall and not clock.realtime:
        clock = PacedClock(clock, wall)
    shared.clock = clock
    measured = built[roles["photodiodes"]]
    durations = [b.duration for b in built.values() if b.duration is not None]
    setup = Setup(rig=composite, haptic=haptic, console=console, clock=clock,
                  duration=min(durations) if durations else None, close=guard.close)
    return setup if measured.evaluator is None else (setup, measured.evaluator)


def _readbacks(rig: Rig, config: RigConfig) -> frozenset[str]:
    """The actuators whose readback follows their set-points on ``rig``: as it declares
    (``readbacks``), else rig.yaml's closed-loop stages."""
    declared = getattr(rig, "readbacks", None)
    if declared is not None:
        return frozenset(declared)
    return frozenset(a for a in ("nanostage", "motorized")
                     if getattr(config.stages, a).closed_loop)


class CompositeRig:
    """Implements ``dualtip.supervisor.rig.Rig`` over the rigs serving the photodiode and
    actuator roles (``sources``: role → rig).

    Each distinct source is read once a tick; the photodiode channels come from the
    photodiodes' source, each readback from its stage's. The sample's time is the
    photodiodes' source's, and advances only on a tick every source's time advanced (a
    source that stops delivering makes the sample stale: the interlocks fault on it). A
    device fault (the shared latch, or a source's ``Reading.fault``) is the sample's. With a
    single source its readings pass through unchanged.
    """

    def __init__(self, sources: dict[str, Rig], faults: DeviceFaults, config: RigConfig):
        rigs: list[Rig] = []
        for source in sources.values():
            if not any(source is known for known in rigs):
                rigs.append(source)
        self._rigs = tuple(rigs)
        self._sources = sources
        self._single = rigs[0] if len(rigs) == 1 else None

        def index(role: str) -> int:
            return next(i for i, known in enumerate(rigs) if known is sources[role])

        self._photodiodes, self._nanostage = index("photodiodes"), index("nanostage")
        self._motorized = index("motorized")
        self._movers = {actuator: sources[actuator].move for actuator in ACTUATORS}
        self._latest: list[Reading | None] = [None] * len(rigs)
        self._last_t = [-math.inf] * len(rigs)
        self._faults = faults
        self._reading = Reading()
        self.devices: dict[str, str] = {}
        """What each device said it is, by role (a controller's ``*IDN?`` …)."""
        self.readbacks = frozenset(
            actuator for actuator in ("nanostage", "motorized")
            if actuator in _readbacks(sources[actuator], config))

    def read(self) -> Reading:
        single = self._single
        if single is not None:
            sample = single.read()
            if sample.fault is None and self._faults.reason is not None:
                sample.fault = self._faults.reason
            return sample
        rigs, latest, last_t = self._rigs, self._latest, self._last_t
        advanced = True
        fault = self._faults.reason
        for i in range(len(rigs)):
            sample = latest[i] = rigs[i].read()
            if sample.t > last_t[i]:
                last_t[i] = sample.t
            else:
                advanced = False
            if fault is None:
                fault = sample.fault
        r, p = self._reading, latest[self._photodiodes]
        r.amplitude_I, r.amplitude_II = p.amplitude_I, p.amplitude_II
        r.deflection_I, r.deflection_II = p.deflection_I, p.deflection_II
        n, out = latest[self._nanostage].nanostage, r.nanostage
        out[0], out[1], out[2] = n[0], n[1], n[2]
        m, out = latest[self._motorized].motorized, r.motorized
        out[0], out[1], out[2] = m[0], m[1], m[2]
        if advanced:
            r.t = p.t
        r.fault = fault
        return r

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        self._movers[actuator](actuator, x, y, z)

    def stop(self) -> None:
        for rig in self._rigs:
            rig.stop()

    def device_travel(self, actuator: str):
        """The device's own range of ``actuator`` (m per axis), when its adapter reports it."""
        report = getattr(self._sources[actuator], "device_travel", None)
        return None if report is None else report(actuator)

    def __repr__(self) -> str:
        names = {role: type(source).__name__ for role, source in self._sources.items()}
        return f"CompositeRig({names})"
