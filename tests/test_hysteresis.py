"""The piezotube's hysteresis compensation (`dualtip.supervisor.estimation.hysteresis`): the
inverse play cancels the tube's play operator for a command history, and the rig wrapper uses it."""

from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.sim.stages import Piezotube
from dualtip.supervisor.estimation.hysteresis import CompensatedRig, PlayInverse, compensated
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model

ROOT = Path(__file__).resolve().parent.parent

WIDTH, SPAN = 0.10, 1e-6
TRAVEL, MAX_STEP = (5e-6, 5e-6, 5e-6), 50e-9


def _history(kind: str, ticks: int = 6000) -> np.ndarray:
    """Intended tube positions (ticks, 3), m: strokes, reversals and slow wandering."""
    rng = np.random.default_rng(3)
    t = np.arange(ticks) * 1e-3
    if kind == "triangle":
        wave = 1.5e-6 * (4 * np.abs((t / 1.3 + 0.25) % 1 - 0.5) - 1)  # from 0
        return np.column_stack([wave, 0.5 * wave, 0.2 * wave])
    if kind == "small_reversals":  # back and forth well inside one span
        wave = 0.2e-6 * np.sin(2 * np.pi * t / 0.7) + 0.05e-6 * np.sin(2 * np.pi * t / 0.13)
        return np.column_stack([wave, -wave, 0.3 * wave])
    steps = rng.normal(0.0, 4e-9, (ticks, 3))  # a random walk of a few µm/s
    return np.cumsum(steps, axis=0)


def _tube_error(intended: np.ndarray, inverse: PlayInverse | None) -> np.ndarray:
    """|tube − intended| per tick (m) of a creep-free simulated tube driven with (or
    without) the inverse."""
    tube = Piezotube(width=WIDTH, span=SPAN, drift=0.0, rng=np.random.default_rng(0))
    out = [0.0, 0.0, 0.0]
    errors = []
    for x, y, z in intended:
        if inverse is None:
            out[:] = x, y, z
        else:
            inverse.command(x, y, z, out)
        tube.command(*out)
        tube.step(1e-3)
        errors.append(np.abs(np.array(tube.position) - (x, y, z)).max())
    return np.array(errors)


@pytest.mark.parametrize("kind", ["triangle", "small_reversals", "random_walk"])
def test_the_inverse_cancels_the_play_to_a_few_nm(kind):
    intended = _history(kind)
    bare = _tube_error(intended, None)
    inverse = PlayInverse(width=WIDTH, span=SPAN, travel=TRAVEL, max_step=MAX_STEP)
    corrected = _tube_error(intended, inverse)
    assert bare.max() > 10e-9  # the play is there to cancel
    assert corrected.max() < 1e-9


def test_a_step_beyond_max_step_is_spread_over_ticks_and_then_caught_up():
    inverse = PlayInverse(width=WIDTH, span=SPAN, travel=TRAVEL, max_step=MAX_STEP)
    intended = np.zeros((200, 3))
    intended[10:] = (1e-6, 0.0, 0.0)  # a 1 µm jump: 20+ ticks of max_step
    out, last = [0.0, 0.0, 0.0], 0.0
    for x, y, z in intended:
        inverse.command(x, y, z, out)
        assert abs(out[0] - last) <= MAX_STEP + 1e-15
        last = out[0]
    assert inverse.position(0) == pytest.approx(1e-6, abs=1e-12)


def test_commands_stay_within_travel():
    inverse = PlayInverse(width=WIDTH, span=SPAN, travel=TRAVEL, max_step=1.0)
    out = [0.0, 0.0, 0.0]
    inverse.command(5e-6, -5e-6, 0.0, out)
    assert out[0] == pytest.approx(5e-6) and out[1] == pytest.approx(-5e-6)


@pytest.mark.parametrize(("width", "span", "max_step"), [(1.0, SPAN, MAX_STEP),
                                                         (-0.1, SPAN, MAX_STEP),
                                                         (WIDTH, SPAN, 0.0)],
                         ids=["width_one", "negative_width", "no_step"])
def test_bad_parameters_are_refused(width, span, max_step):
    with pytest.raises(ValueError):
        PlayInverse(width=width, span=span, travel=TRAVEL, max_step=max_step)


class _Recorder:
    def __init__(self):
        self.moves = []
        self.extra = "adapter's"

    def read(self):
        return None

    def move(self, actuator, x, y, z):
        self.moves.append((actuator, x, y, z))

    def stop(self):
        self.moves.append(("stop",))


def _rig(overrides=None) -> RigConfig:
    return load_model(RigConfig, ROOT / "config" / "rig.yaml", overrides)


def test_the_default_rig_compensates_only_the_piezotube():
    adapter = _Recorder()
    rig = compensated(adapter, _rig())
    assert isinstance(rig, CompensatedRig) and rig.extra == "adapter's"
    rig.move("nanostage", 1e-6, 0.0, 0.0)
    rig.move("piezotube", 40e-9, 0.0, 0.0)  # inside the play: the tube moves 1 − w as far
    assert adapter.moves[0] == ("nanostage", 1e-6, 0.0, 0.0)
    assert adapter.moves[1][1] == pytest.approx(40e-9 / (1 - 0.10))


def test_switched_off_the_adapter_is_used_as_it_is():
    adapter = _Recorder()
    assert compensated(adapter, _rig({"piezotube_model": {"compensate": False}})) is adapter


def test_a_model_without_hysteresis_is_an_identity_until_updated():
    """The wrapper is there for the identified model (the calibrate leaf updates it)."""
    adapter = _Recorder()
    rig = compensated(adapter, _rig({"piezotube_model": {"hysteresis": 0.0}}))
    assert isinstance(rig, CompensatedRig)
    rig.move("piezotube", 40e-9, -30e-9, 0.0)
    assert adapter.moves[-1] == ("piezotube", 40e-9, -30e-9, 0.0)
    rig.inverse.update(width=0.1, span=1e-6, gain=1.0)
    rig.move("piezotube", 80e-9, -30e-9, 0.0)  # inside the play (at rest at 0): 1/(1 − w)
    assert adapter.moves[-1][1] == pytest.approx(80e-9 / 0.9)


def test_the_inverse_cancels_a_tube_gain():
    gain = 1.05
    inverse = PlayInverse(width=WIDTH, span=SPAN, gain=gain, travel=TRAVEL, max_step=MAX_STEP)
    tube = Piezotube(width=WIDTH, span=SPAN, drift=0.0, rng=np.random.default_rng(0))
    out = [0.0, 0.0, 0.0]
    errors = []
    for x, y, z in _history("triangle"):
        inverse.command(x, y, z, out)
        tube.command(*out)
        tube.step(1e-3)
        errors.append(np.abs(gain * np.array(tube.position) - (x, y, z)).max())
        assert inverse.position(0) == pytest.approx(x, abs=1e-12)
    assert max(errors) < 1e-9


def test_an_update_keeps_the_tube_where_the_new_model_believes_it():
    """After an update the model's belief for the last command is continuous: commanding
    that belief sends the same command again (no jump)."""
    inverse = PlayInverse(width=WIDTH, span=SPAN, travel=TRAVEL, max_step=MAX_STEP)
    out = [0.0, 0.0, 0.0]
    for x, y, z in _history("triangle")[:900]:
        inverse.command(x, y, z, out)
    sent = [inverse.sent(axis) for axis in range(3)]
    inverse.update(width=0.13, span=1.2e-6, gain=1.04, play={2: sent[2] - 0.6e-6})
    assert inverse.model == (0.13, 1.2e-6, 1.04)
    assert inverse.play(2) == pytest.approx(sent[2] - 0.6e-6)
    belief = [inverse.position(axis) for axis in range(3)]
    inverse.command(*belief, out)
    assert out == pytest.approx(sent, abs=1e-15)


# -- the unrolled tick against the per-axis form the module docstring writes ------------------


def _reference(inverse: PlayInverse, target: float, axis: int) -> float:
    """One axis of the compensation as the module docstring states it, with ``min``/``max``
    on the model's parameters (the code before it was unrolled); updates ``inverse``'s
    state on ``axis`` as `PlayInverse.command` does."""
    width, half, play = inverse._width, inverse._half, inverse._play[axis]
    target /= inverse._gain
    command = (target - width * play) / (1.0 - width)
    if command > play + half:
        command = target + width * half
    elif command < play - half:
        command = target - width * half
    last, step, bound = inverse._last[axis], inverse._max_step, inverse._travel[axis]
    command = min(max(command, last - step, -bound), last + step, bound)
    inverse._last[axis] = command
    inverse._play[axis] = min(max(play, command - half), command + half)
    return command


MODELS = [(0.0, 0.0, 1.0), (WIDTH, SPAN, 1.0), (0.13, 1.2e-6, 1.04), (0.37, 0.3e-6, 0.93)]
"""``(width, span, gain)``: no hysteresis, the tests' tube, an identified one, a wide play."""


@pytest.mark.parametrize(("width", "span", "gain"), MODELS)
def test_the_unrolled_command_is_the_per_axis_form_bit_for_bit(width, span, gain):
    """Every state (play inside, on either edge; last command near either travel end) and
    every target (inside the play, beyond it, beyond the step, beyond the travel, ±0.0):
    the same command, the same play state, to the bit."""
    travel, max_step = (5e-6, 4e-6, 3e-6), 50e-9
    unrolled = PlayInverse(width=width, span=span, gain=gain, travel=travel,
                           max_step=max_step)
    reference = PlayInverse(width=width, span=span, gain=gain, travel=travel,
                            max_step=max_step)
    rng = np.random.default_rng(17)
    offsets = [0.0, -0.0, 1e-12, 20e-9, 49.9e-9, 50e-9, 0.3e-6, 0.6e-6, 2e-6, 9e-6]
    out, compared = [0.0, 0.0, 0.0], 0
    for last in (0.0, 1.3e-6, -2.9e-6, 4.99e-6):
        for state in (last - span / 2, last, last + span / 2, last + 0.3 * span):
            for offset in offsets:
                for sign in (1.0, -1.0):
                    targets = [last + sign * offset,
                               last - sign * offset * 0.7,
                               last + sign * offset * float(rng.uniform(0.0, 1.0))]
                    for inverse in (unrolled, reference):
                        inverse._last[:] = [last] * 3
                        inverse._play[:] = [state] * 3
                    unrolled.command(*targets, out)
                    expected = [_reference(reference, target, axis)
                                for axis, target in enumerate(targets)]
                    assert [v.hex() for v in out] == [v.hex() for v in expected]
                    assert [v.hex() for v in unrolled._play] == [v.hex() for v in
                                                                 reference._play]
                    assert unrolled._last == reference._last
                    compared += 3
    assert compared == 4 * 4 * len(offsets) * 2 * 3


def test_the_unrolled_command_follows_a_history_bit_for_bit():
    """Through the three histories and a model update half-way, as the calibration does."""
    for kind in ("triangle", "small_reversals", "random_walk"):
        intended = _history(kind, ticks=3000)
        unrolled = PlayInverse(width=WIDTH, span=SPAN, travel=TRAVEL, max_step=MAX_STEP)
        reference = PlayInverse(width=WIDTH, span=SPAN, travel=TRAVEL, max_step=MAX_STEP)
        out = [0.0, 0.0, 0.0]
        for tick, (x, y, z) in enumerate(intended):
            if tick == 1500:
                for inverse in (unrolled, reference):
                    inverse.update(width=0.13, span=1.2e-6, gain=1.04, play={2: -0.1e-6})
            unrolled.command(float(x), float(y), float(z), out)
            expected = [_reference(reference, float(v), axis) for axis, v in
                        enumerate((x, y, z))]
            assert [v.hex() for v in out] == [v.hex() for v in expected], (kind, tick)
        assert [v.hex() for v in unrolled._play] == [v.hex() for v in reference._play]
