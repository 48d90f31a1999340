"""A leaf state's running plan: switches S1/S2, the handle mapping, couplings, detectors.

Built once when the leaf is entered (the cache DESIGN.md asks for); ``step`` is the hot
path and only does float arithmetic and direct calls.

What a plugin does at run time is checked in the same tick (issue 16): a coupling, detector
or automation that raises anything (``SystemExit``, ``KeyboardInterrupt`` included), a coupling
that returns anything but a finite float, a detector or automation that returns anything
but an event name or None, or one that changes a measured signal (the amplitudes, forces,
their selection, the time) raises ``PluginFault`` naming the plugin, its hook and the state;
the loop faults on it. Couplings only get a ``ReadOnlySignals`` view, so they cannot write
at all. ``RigFault`` raised by a plugin passes through unchanged: it is the plugin's finding
about the rig. The checks cost a type test and a subtraction per coupling, and identity
tests of six floats after a detector or automation ran: no allocation.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.registry import describe, shown
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.faults import PluginFault, RigFault
from dualtip.supervisor.tick.signals import APPROACH, NAN, ReadOnlySignals, Signals

__all__ = ["AXES", "SPECIALISING_CALLS", "Phase", "Plan", "specialise"]

AXES = {"x": 0, "y": 1, "z": 2}
SPECIALISING_CALLS = 8
"""Calls after which CPython 3.11 specialises a function's bytecode ("quickening"): before
that every attribute access takes the generic look-up (the type's MRO, then a dict)."""


class Plan:
    """What a leaf's ``Phase`` takes from its spec, its task's protocol entry and the rig's
    configuration, and nothing of the run's state: the switches' axes, the handle's gain and
    the couplings' names (``{feedback}`` filled in). ``Supervisor`` resolves one per task
    leaf when the machine is built, so an entry (cold on a 4 kHz tick) does not. The
    plugins' factories are looked up on entry: the registry is the run's to change."""

    __slots__ = ("axes", "couplings", "gain", "names")

    def __init__(self, spec: LeafSpec, run: RunContext, task):
        feedback = getattr(task.task, "feedback", "")
        self.axes = tuple(AXES[a] for a in spec.axes)
        self.gain = -run.config.haptic.alpha_d if spec.actuator == "nanostage" else (
            run.config.haptic.alpha_d)
        self.names = [name.format(feedback=feedback) for _, name in spec.couplings]
        self.couplings = tuple((AXES[axis], axis, name)
                               for (axis, _), name in zip(spec.couplings, self.names,
                                                          strict=True))
        """``(axis index, axis, name)`` of each coupling."""


class Phase:
    """What the loop runs while one leaf state is active."""

    __slots__ = (
        "_axes",
        "_gain",
        "_measured",
        "_origin",
        "_ref_handle",
        "_ref_setpoint",
        "_tip_from",
        "_view",
        "_watch",
        "_who",
        "actuator",
        "automation",
        "couplings",
        "detectors",
        "name",
        "photodiode",
        "spec",
    )

    def __init__(self, name: str, spec: LeafSpec, run: RunContext, reading: Reading,
                 handle: tuple[float, float, float], plan: Plan | None = None):
        self.name, self.spec = name, spec
        self.actuator = spec.actuator
        self.photodiode = spec.photodiode
        task = run.tasks[run.current]  # ``run.task``, without its call
        if plan is None:
            plan = Plan(spec, run, task)
        self._axes = plan.axes
        self._gain = plan.gain
        self._ref_handle = handle
        self._ref_setpoint = list(run.setpoints[spec.actuator]) if spec.actuator else None
        self._tip_from = spec.actuator
        """Where ``step`` takes the driven point ``tip_*`` from (m, the sample frame: the point
        the couplings render against). For the nanostage it is minus the stage's set-point
        (the tip moves by minus the stage's motion, relative to ``pickup`` once a sphere is
        grasped): the closed-loop stage follows its set-point within ≈ 1 ms, but a spring
        rendered on the readback would carry that lag plus a tick, and at ``k_y·α_d`` =
        5000 N/m on the handle the delay's negative damping (``k·T`` ≈ 14 N·s/m) exceeds the
        device's and the hand's (≈ 10 N·s/m): Eq. 4 and Eq. 3's contact spring would
        oscillate. Measurements that need the true position (the guide's contact points)
        read the readback themselves. The open-loop piezotube has no readback: its point is
        the command being sent. The motorized stage's is its readback."""
        self._origin = task.pickup or (0.0, 0.0, 0.0)
        self._view: ReadOnlySignals | None = None
        self._who = (run.registry, plan.names)
        """What names a plugin in a fault (``_plugin``): built only when one faults."""
        registry, parameters, built = run.registry, task.couplings, self._built
        couplings = []  # plain loops: a cold entry pays for each generator's frame
        for i, (index, axis, name) in enumerate(plan.couplings):
            couplings.append((index, built("couplings", i, registry.get("couplings", name),
                                           parameters, axis)))
        self.couplings = tuple(couplings)
        for i, (_, coupling) in enumerate(couplings):
            built("couplings", i, coupling.reset)
        detectors = []
        for i, name in enumerate(spec.detectors):
            detectors.append(built("detectors", i, registry.get("detectors", name), spec, run))
        self.detectors = tuple(detectors)
        self.automation = (built("automations", 0, registry.get("automations", spec.automation),
                                 spec, run, reading) if spec.automation else None)
        self._watch = bool(self.detectors) or self.automation is not None
        self._measured = [NAN] * 7
        """The measured signals as the tick set them, to tell a plugin's write."""

    def latch(self, run: RunContext, sig: Signals, view: ReadOnlySignals | None = None) -> None:
        """Copy the task's latched values the couplings read into ``sig``; the couplings
        read ``view`` (a ``ReadOnlySignals`` of ``sig``, made here when None or of another
        ``Signals``)."""
        if view is None or view._signals is not sig:
            view = self._view
            if view is None or view._signals is not sig:
                view = ReadOnlySignals(sig)
        self._view = view
        task = run.tasks[run.current]
        tip = self.spec.tip
        sig.approach = APPROACH.get(tip, 1.0)
        sig.free_amplitude = task.free_amplitude.get(tip, NAN)
        sig.grasp_line = task.grasp_line.get(tip, NAN)
        sig.grip_offset = task.grip_offset
        sig.pull_off_height = task.pull_off_height
        sig.transport_stiffness = task.transport_stiffness

    def step(self, reading: Reading, sig: Signals, handle, cmd: Command, dt: float) -> str | None:
        """One tick: select signals, drive the actuator, sum the couplings, run detectors.

        Raises ``PluginFault`` when a plugin misbehaves (module docstring).
        """
        diode = self.photodiode
        if diode == "I":
            sig.amplitude, sig.force = sig.amplitude_I, sig.force_I
        elif diode == "II":
            sig.amplitude, sig.force = sig.amplitude_II, sig.force_II
        elif diode == "sum":
            sig.amplitude, sig.force = NAN, sig.force_I + sig.force_II
        measured = self._measured
        if self._watch:
            measured[0], measured[1], measured[2] = sig.t, sig.amplitude_I, sig.amplitude_II
            measured[3], measured[4] = sig.force_I, sig.force_II
            measured[5], measured[6] = sig.amplitude, sig.force
        cmd.actuator = self.actuator
        event = None
        automation = self.automation
        if automation is not None:
            try:
                event = automation(reading, sig, cmd, dt)
            except RigFault:
                raise
            except BaseException as exc:
                raise self._fault("automations", 0, f"raised {describe(exc)}") from exc
            if event is not None and type(event) is not str:
                raise self._fault("automations", 0, f"returned {shown(event)}, not an event "
                                  "name or None")
            if self._tampered(sig, measured):
                raise self._fault("automations", 0, self._tampering(sig, measured))
        elif self._ref_setpoint is not None:
            ref_s, ref_h, gain = self._ref_setpoint, self._ref_handle, self._gain
            sp = cmd.setpoint
            sp[0], sp[1], sp[2] = ref_s[0], ref_s[1], ref_s[2]
            for axis in self._axes:
                sp[axis] = ref_s[axis] + gain * (handle[axis] - ref_h[axis])
        source = self._tip_from  # the driven point, m (``_tip_from``'s docstring)
        if source == "nanostage":
            n, o = cmd.setpoint, self._origin
            sig.tip_x, sig.tip_y, sig.tip_z = o[0] - n[0], o[1] - n[1], o[2] - n[2]
        elif source == "piezotube":
            sp = cmd.setpoint
            sig.tip_x, sig.tip_y, sig.tip_z = sp[0], sp[1], sp[2]
        elif source == "motorized":
            m = reading.motorized
            sig.tip_x, sig.tip_y, sig.tip_z = m[0], m[1], m[2]
        force, view = cmd.force, self._view
        force[0] = force[1] = force[2] = 0.0
        for axis, coupling in self.couplings:
            try:
                value = coupling(view, dt)
            except BaseException as exc:
                raise self._fault("couplings", coupling, f"raised {describe(exc)}") from exc
            if type(value) is not float or value - value != 0.0:  # NaN and ±inf fail too
                value = self._finite(coupling, value)
            force[axis] += value
        index = -1
        for check in self.detectors:
            index += 1
            try:
                fired = check(reading, sig)
            except RigFault:
                raise
            except BaseException as exc:
                raise self._fault("detectors", index, f"raised {describe(exc)}") from exc
            if self._tampered(sig, measured):
                raise self._fault("detectors", index, self._tampering(sig, measured))
            if fired is not None:
                if type(fired) is not str:
                    raise self._fault("detectors", index, f"returned {shown(fired)}, not an "
                                      "event name or None")
                return fired
        return event

    # -- faults of plugins (the slow path) ----------------------------------------------------

    def _built(self, kind: str, which: int, factory, *args):
        """``factory(*args)`` at the leaf's entry; what it raises is the plugin's fault."""
        try:
            return factory(*args)
        except RigFault:
            raise
        except BaseException as exc:
            raise PluginFault(f"{self._plugin(kind, which)} raised {describe(exc)} while "
                              f"{self.name} was entered") from exc

    @staticmethod
    def _tampered(sig: Signals, measured: list) -> bool:
        """True when a measured signal is no longer the very float the tick put there."""
        return (sig.force is not measured[6] or sig.amplitude is not measured[5]
                or sig.force_I is not measured[3] or sig.force_II is not measured[4]
                or sig.amplitude_I is not measured[1] or sig.amplitude_II is not measured[2]
                or sig.t is not measured[0])

    @staticmethod
    def _tampering(sig: Signals, measured: list) -> str:
        names = ("t", "amplitude_I", "amplitude_II", "force_I", "force_II", "amplitude",
                 "force")
        changed = [name for name, was in zip(names, measured, strict=True)
                   if getattr(sig, name) is not was]
        return f"changed the measured signal(s) {', '.join(changed)}"

    def _finite(self, coupling, value: object) -> float:
        """``value`` as a float if it is a finite float (a NumPy float is one), else the
        coupling's fault."""
        if isinstance(value, float) and value - value == 0.0:
            return float(value)
        raise self._fault("couplings", coupling,
                          f"returned {shown(value)}, not a finite float (N)")

    def _fault(self, kind: str, which, what: str) -> PluginFault:
        """The fault of the plugin that provided ``kind`` number ``which`` (or the coupling
        object ``which``)."""
        if kind == "couplings" and not isinstance(which, int):
            which = next(i for i, (_, c) in enumerate(self.couplings) if c is which)
        return PluginFault(f"{self._plugin(kind, which)} {what} in {self.name}")

    def _plugin(self, kind: str, which: int) -> str:
        """The plugin that provided ``kind`` number ``which`` of this leaf (``_who``)."""
        registry, couplings = self._who
        spec = self.spec
        names = {"couplings": couplings, "detectors": spec.detectors,
                 "automations": [spec.automation]}[kind]
        return _who(registry, kind, names[which])


def _who(registry, kind: str, name: str) -> str:
    """``coupling 'assist_z' (plugin 'couplings', hook dualtip_couplings)``."""
    provided = registry.provided[kind].get(name)
    source = provided.source if provided is not None else "?"
    return f"{kind[:-1]} {name!r} (plugin {source!r}, hook dualtip_{kind})"


def specialise(run: RunContext) -> None:
    """Build an idle ``Phase``, latch it onto scratch signals and build through its
    ``_built`` (a no-op factory), ``SPECIALISING_CALLS`` times, before the first tick, so
    that a run's first leaf entries run the interpreter's specialised code: unspecialised,
    a phase's construction and latch cost ≈ 15 % more instructions and cache misses of the
    entry tick (callgrind, the first entries of the 4 kHz pick-and-place). Nothing of the
    run is written: an idle leaf has no plugins and no actuator, ``tuple`` is the factory
    ``_built`` calls, and only the scratch ``Signals`` are latched. A run without tasks has no
    task context to build from: nothing is done."""
    if not run.tasks or not 0 <= run.current < len(run.tasks):
        return
    scratch = Signals()
    for _ in range(SPECIALISING_CALLS):
        phase = Phase("idle", IDLE_SPEC, run, None, (0.0, 0.0, 0.0))
        phase.latch(run, scratch)
        phase._built("couplings", 0, tuple)  # what builds each plugin: no plugin called


IDLE_SPEC = LeafSpec("idle", "")
"""The leaf ``specialise`` builds: no switches, couplings, detectors or automation."""
