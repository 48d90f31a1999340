"""A leaf state's running plan: switches S1/S2, the handle mapping, couplings, detectors.

Built once when the leaf is entered (the cache DESIGN.md asks for); ``step`` is the hot
path and only does float arithmetic and direct calls.
"""

from __future__ import annotations

from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.rig import Reading
from dualtip.supervisor.tick.context import Command, RunContext
from dualtip.supervisor.tick.signals import APPROACH, NAN, Signals

__all__ = ["AXES", "Phase"]

AXES = {"x": 0, "y": 1, "z": 2}


class Phase:
    """What the loop runs while one leaf state is active."""

    __slots__ = (
        "_axes",
        "_gain",
        "_origin",
        "_ref_handle",
        "_ref_setpoint",
        "_tip_from",
        "actuator",
        "automation",
        "couplings",
        "detectors",
        "name",
        "photodiode",
        "spec",
    )

    def __init__(self, name: str, spec: LeafSpec, run: RunContext, reading: Reading,
                 handle: tuple[float, float, float]):
        self.name, self.spec = name, spec
        self.actuator = spec.actuator
        self.photodiode = spec.photodiode
        task = run.task
        self._axes = tuple(AXES[a] for a in spec.axes)
        self._gain = -run.config.haptic.alpha_d if spec.actuator == "nanostage" else (
            run.config.haptic.alpha_d)
        self._ref_handle = handle
        self._ref_setpoint = list(run.setpoints[spec.actuator]) if spec.actuator else None
        self._tip_from = spec.actuator
        self._origin = task.pickup or (0.0, 0.0, 0.0)
        feedback = getattr(task.task, "feedback", "")
        registry = run.registry
        self.couplings = tuple(
            (AXES[axis], registry.get("couplings", name.format(feedback=feedback))(
                task.couplings, axis))
            for axis, name in spec.couplings
        )
        for _, coupling in self.couplings:
            coupling.reset()
        self.detectors = tuple(registry.get("detectors", d)(spec, run) for d in spec.detectors)
        self.automation = (registry.get("automations", spec.automation)(spec, run, reading)
                           if spec.automation else None)

    def latch(self, run: RunContext, sig: Signals) -> None:
        """Copy the task's latched values the couplings read into ``sig``."""
        task = run.task
        tip = self.spec.tip
        sig.approach = APPROACH.get(tip, 1.0)
        sig.free_amplitude = task.free_amplitude.get(tip, NAN)
        sig.grasp_line = task.grasp_line.get(tip, NAN)
        sig.grip_offset = task.grip_offset
        sig.pull_off_height = task.pull_off_height
        sig.transport_stiffness = task.transport_stiffness

    def step(self, reading: Reading, sig: Signals, handle, cmd: Command, dt: float) -> str | None:
        """One tick: select signals, drive the actuator, sum the couplings, run detectors."""
        diode = self.photodiode
        if diode == "I":
            sig.amplitude, sig.force = sig.amplitude_I, sig.force_I
        elif diode == "II":
            sig.amplitude, sig.force = sig.amplitude_II, sig.force_II
        elif diode == "sum":
            sig.amplitude, sig.force = NAN, sig.force_I + sig.force_II
        cmd.actuator = self.actuator
        event = None
        if self.automation is not None:
            event = self.automation(reading, sig, cmd, dt)
        elif self._ref_setpoint is not None:
            ref_s, ref_h, gain = self._ref_setpoint, self._ref_handle, self._gain
            sp = cmd.setpoint
            sp[0], sp[1], sp[2] = ref_s[0], ref_s[1], ref_s[2]
            for axis in self._axes:
                sp[axis] = ref_s[axis] + gain * (handle[axis] - ref_h[axis])
        self._tip(reading, sig, cmd)
        force = cmd.force
        force[0] = force[1] = force[2] = 0.0
        for axis, coupling in self.couplings:
            force[axis] += coupling(sig, dt)
        for check in self.detectors:
            fired = check(reading, sig)
            if fired is not None:
                return fired
        return event

    def _tip(self, reading: Reading, sig: Signals, cmd: Command) -> None:
        """The driven point in the sample frame (m), the point the couplings render against.

        For the nanostage it is minus the stage's set-point (the tip moves by minus the
        stage's motion, relative to ``pickup`` once a sphere is grasped): the closed-loop
        stage follows its set-point within ≈ 1 ms, but a spring rendered on the readback
        would carry that lag plus a tick, and at ``k_y·α_d`` = 5000 N/m on the handle the
        delay's negative damping (``k·T`` ≈ 14 N·s/m) exceeds the device's and the hand's
        (≈ 10 N·s/m): Eq. 4 and Eq. 3's contact spring would oscillate. Measurements that
        need the true position (the guide's contact points) read the readback themselves.
        The open-loop piezotube has no readback: its point is the command being sent.
        """
        source = self._tip_from
        if source == "nanostage":
            n, o = cmd.setpoint, self._origin
            sig.tip_x, sig.tip_y, sig.tip_z = o[0] - n[0], o[1] - n[1], o[2] - n[2]
        elif source == "piezotube":
            sp = cmd.setpoint
            sig.tip_x, sig.tip_y, sig.tip_z = sp[0], sp[1], sp[2]
        elif source == "motorized":
            m = reading.motorized
            sig.tip_x, sig.tip_y, sig.tip_z = m[0], m[1], m[2]
