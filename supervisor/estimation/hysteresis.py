"""Compensation of the piezotube's hysteresis: the set-point is pre-shaped so the tube lands
where the supervisor meant it to (SPEC §3 item 6: Tip II has no readback).

The tube's model (rig config ``piezotube_model``, then what the coarse ``calibrate`` leaf
identifies on the rig: ``dualtip.supervisor.estimation.play_fit``) is one play operator of
half-width ``r = span/2`` weighing ``w`` against the command ``c``, scaled by the tube's
``gain``::

    p ← clamp(p, c − r, c + r)          (the play's state, m)
    tube = gain·((1 − w)·c + w·p)       (m)

so after a long excursion the tube lags its command by ``gain·w·r`` and a reversal sweeps the
lag across ``±gain·w·r`` over one span. `PlayInverse` keeps its own copy of ``p`` from the
commands it has actually sent and, for an intended position ``y``, sends the command the
model maps onto ``y`` (the inverse of this Prandtl–Ishlinskii operator is piecewise linear;
with ``u = y/gain``): inside the play ``c = (u − w·p)/(1 − w)``; on its upper edge
``c = u + w·r``; on its lower edge ``c = u − w·r``. `PlayInverse.update` replaces the model
(identified parameters, and the play's state the identification ended with). The
compensated command is kept within the stage's travel and maximum step per tick (`Safety`
checks the intended set-point; this keeps the command the tube receives within the same
limits), and the state follows what was really sent, so a clamped tick costs accuracy only
until the model has caught up.

What no model of commands can cancel stays: creep (the tube's slow drift), what the
identification got wrong, and the play's state before the first command (assumed at rest
at zero, as the tube is powered up; an excursion over one span settles it whatever it was).
"""

from __future__ import annotations

from collections.abc import Callable

from dualtip.supervisor.inputs.rig_config import PiezotubeModel, RigConfig, Stage
from dualtip.supervisor.rig import Reading, Rig

__all__ = ["CompensatedRig", "PlayInverse", "compensated"]


class PlayInverse:
    """Per-axis inverse of the piezotube's play hysteresis (see the module docstring).

    ``width`` is the play's weight ``w`` (0 ≤ w < 1), ``span`` its full width (m), ``gain``
    the tube's metres per commanded metre; ``travel`` the per-axis half-range (m) and
    ``max_step`` the largest command change per call (m) the result is kept within.
    `command` fills ``out`` with the command (m) that puts the tube at the intended
    ``(x, y, z)`` (m).

    `command` runs every tick of a piezotube leaf, so it is the inverse unrolled: the three
    axes written out in plain float comparisons (no ``min``/``max`` calls, no per-axis
    call, no allocation), from the model's constants computed once in `update` —
    ``1 − w`` and the edge offset ``w·r`` (m). Each expression is the one the module
    docstring states, evaluated in the same order, and the clamps compare as
    ``min``/``max`` compare (an argument replaces the running value only if strictly
    beyond it), so the commands are bit for bit those of the per-axis form
    (``tests/test_hysteresis.py`` checks it on a grid of states and targets).
    """

    __slots__ = ("_edge", "_gain", "_half", "_inside", "_last", "_max_step", "_play",
                 "_travel", "_width")

    def __init__(self, *, width: float, span: float, travel: tuple[float, float, float],
                 max_step: float, gain: float = 1.0):
        _check(width, span, gain)
        if max_step <= 0.0:
            raise ValueError(f"need max_step > 0, got {max_step=}")
        self._travel = tuple(travel)
        self._max_step = max_step
        self._play = [0.0, 0.0, 0.0]
        self._last = [0.0, 0.0, 0.0]
        self._use(width, span, gain)

    def _use(self, width: float, span: float, gain: float) -> None:
        """The model's constants: ``w``, ``r = span/2`` (m), ``gain``, ``1 − w`` (the slope
        inside the play) and ``w·r`` (m, the command's offset on the play's edges)."""
        self._width, self._half, self._gain = width, span / 2.0, gain
        self._inside = 1.0 - width
        self._edge = width * self._half

    @property
    def model(self) -> tuple[float, float, float]:
        """``(width, span, gain)`` of the model in use."""
        return self._width, 2.0 * self._half, self._gain

    def sent(self, axis: int) -> float:
        """The last command sent on ``axis`` (m)."""
        return self._last[axis]

    def play(self, axis: int) -> float:
        """The model's play state on ``axis`` (m, in command units)."""
        return self._play[axis]

    def update(self, *, width: float, span: float, gain: float,
               play: dict[int, float] | None = None) -> None:
        """Use the model ``(width, span, gain)`` from now on; ``play`` gives the play state
        (m) of the axes it was identified on, the others keep theirs within the new play."""
        _check(width, span, gain)
        self._use(width, span, gain)
        for axis in range(3):
            last, half = self._last[axis], self._half
            state = (play or {}).get(axis, self._play[axis])
            self._play[axis] = min(max(state, last - half), last + half)

    def command(self, x: float, y: float, z: float, out: list[float]) -> None:
        """The command (m) for the intended tube position ``(x, y, z)`` (m), into ``out``;
        the play's state follows the command sent."""
        width, half, gain, inside, edge = (self._width, self._half, self._gain, self._inside,
                                           self._edge)
        step = self._max_step
        play, last = self._play, self._last
        bound_x, bound_y, bound_z = self._travel

        # x: the inverse inside the play, or on its edge; then the step and the travel
        u = x / gain
        p = play[0]
        c = (u - width * p) / inside
        if c > p + half:
            c = u + edge
        elif c < p - half:
            c = u - edge
        previous = last[0]
        low, high = previous - step, previous + step
        if low > c:
            c = low
        if -bound_x > c:
            c = -bound_x
        if high < c:
            c = high
        if bound_x < c:
            c = bound_x
        low, high = c - half, c + half
        if low > p:
            p = low
        if high < p:
            p = high
        last[0] = out[0] = c
        play[0] = p

        # y, the same
        u = y / gain
        p = play[1]
        c = (u - width * p) / inside
        if c > p + half:
            c = u + edge
        elif c < p - half:
            c = u - edge
        previous = last[1]
        low, high = previous - step, previous + step
        if low > c:
            c = low
        if -bound_y > c:
            c = -bound_y
        if high < c:
            c = high
        if bound_y < c:
            c = bound_y
        low, high = c - half, c + half
        if low > p:
            p = low
        if high < p:
            p = high
        last[1] = out[1] = c
        play[1] = p

        # z, the same
        u = z / gain
        p = play[2]
        c = (u - width * p) / inside
        if c > p + half:
            c = u + edge
        elif c < p - half:
            c = u - edge
        previous = last[2]
        low, high = previous - step, previous + step
        if low > c:
            c = low
        if -bound_z > c:
            c = -bound_z
        if high < c:
            c = high
        if bound_z < c:
            c = bound_z
        low, high = c - half, c + half
        if low > p:
            p = low
        if high < p:
            p = high
        last[2] = out[2] = c
        play[2] = p

    def position(self, axis: int) -> float:
        """Where the model puts the tube on ``axis`` after the last command, m."""
        command = self._last[axis]
        return self._gain * (command + self._width * (self._play[axis] - command))


def _check(width: float, span: float, gain: float) -> None:
    if not 0.0 <= width < 1.0 or span < 0.0 or gain <= 0.0:
        raise ValueError(f"need 0 <= width < 1, span >= 0, gain > 0; got "
                         f"{width=}, {span=}, {gain=}")


class CompensatedRig:
    """A rig adapter whose piezotube commands go through a `PlayInverse`.

    ``read`` and ``stop`` are the wrapped adapter's own bound methods (the tick's read goes
    through no extra call); ``move`` passes the piezotube's commands through ``inverse``
    and every other actuator's straight on. Any adapter-specific attribute is the wrapped
    adapter's (``adapter``).
    """

    __slots__ = ("_command", "_move", "_out", "adapter", "inverse", "read", "stop")

    def __init__(self, adapter: Rig, inverse: PlayInverse):
        self.adapter = adapter
        self.inverse = inverse
        self.read: Callable[[], Reading] = adapter.read
        self.stop: Callable[[], None] = adapter.stop
        self._move = adapter.move
        self._command = inverse.command
        self._out = [0.0, 0.0, 0.0]

    def move(self, actuator: str, x: float, y: float, z: float) -> None:
        if actuator == "piezotube":
            out = self._out
            self._command(x, y, z, out)
            self._move(actuator, out[0], out[1], out[2])
        else:
            self._move(actuator, x, y, z)

    def __getattr__(self, name: str):
        return getattr(self.adapter, name)


def compensated(adapter: Rig, config: RigConfig) -> Rig:
    """``adapter`` with the piezotube compensated per ``config.piezotube_model``; ``adapter``
    itself when compensation is switched off. A model without hysteresis is compensated
    too (an identity until the ``calibrate`` leaf identifies the tube and updates it)."""
    model: PiezotubeModel = config.piezotube_model
    if not model.compensate:
        return adapter
    stage: Stage = config.stages.piezotube
    inverse = PlayInverse(width=model.hysteresis, span=model.hysteresis_span, gain=model.gain,
                          travel=tuple(t / 2.0 for t in stage.travel), max_step=stage.max_step)
    return CompensatedRig(adapter, inverse)
