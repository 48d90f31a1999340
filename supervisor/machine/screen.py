"""The supervisor's screen: what the operator is shown beside the phase and its prompt.

``Console.show(state, prompt, display)`` receives one ``Screen``; it reads live values (the
loop updates the signals in place), so a console may look at it at any time.
"""

from __future__ import annotations

from dualtip.supervisor.tick.context import RunContext
from dualtip.supervisor.tick.signals import Signals

__all__ = ["Screen"]


class Screen:
    """The summed or selected tip force (N), the driven point (m, sample frame; relative to
    the pick-up while a sphere is carried), the scene estimate of the task's sphere (its
    centre, m: where the supervisor believes it is, carried with the nanostage readback) and
    the task's target as resolved when it started (m)."""

    __slots__ = ("_run", "_signals")

    def __init__(self, run: RunContext, signals: Signals):
        self._run, self._signals = run, signals

    @property
    def force(self) -> float:
        return self._signals.force

    @property
    def tip_x(self) -> float:
        return self._signals.tip_x

    @property
    def tip_y(self) -> float:
        return self._signals.tip_y

    @property
    def tip_z(self) -> float:
        return self._signals.tip_z

    @property
    def sphere(self) -> tuple[float, float, float] | None:
        """The task's sphere as estimated now (x, y, z; m), None between tasks."""
        run = self._run
        if not run.tasks or run.current >= len(run.tasks):
            return None
        sig = self._signals
        return run.scene.centre(run.task.task.sphere, (sig.stage_x, sig.stage_y, sig.stage_z))

    @property
    def target(self) -> tuple[float, float, float] | None:
        """The task's resolved target (x, y, z; m), None before it is resolved."""
        run = self._run
        return run.task.target if run.tasks else None
