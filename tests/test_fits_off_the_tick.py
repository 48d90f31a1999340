"""Issue 17: the fits that overran a 4 kHz tick run off it (``tick.offload``): a retract's
amplitude curve, the calibration's play fit and Tip I's sphere size at full contact. The
tick that submits a fit computes none; on a virtual clock the result is used on the stated
tick; on the wall clock a result not yet back holds what needs it. Explicit ticks, no
sleeps."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from dualtip.plugins.automations import calibrate, height
from dualtip.plugins.detectors import guide
from dualtip.supervisor.estimation.amplitude import AmplitudeCurve, fit_approach
from dualtip.supervisor.estimation.play_fit import PlayFitter
from dualtip.supervisor.machine.groups import LeafSpec
from dualtip.supervisor.tick.offload import Offload
from test_amplitude_curve import A0, K_N, NM, descent
from test_play_fit import LEG, sweep

DT = 2.5e-4
"""s: a 4 kHz tick; the offload's 20 ms are 80 of them."""


class Counted:
    """``fn`` counting its calls."""

    def __init__(self, fn):
        self.fn, self.calls = fn, 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        return self.fn(*args, **kwargs)


class Withheld(Offload):
    """A wall clock's offload whose helper has not sent the result back yet (``back``)."""

    back = False

    def ready(self, job) -> bool:
        return self.back and super().ready(job)


# -- a retract: its approach fitted 20 ms after entry, the rise capped meanwhile -------------


def retract_run(offload: Offload) -> SimpleNamespace:
    task = SimpleNamespace(approaches={"I": descent(12.5 * NM)}, free_amplitude={"I": A0},
                           amplitude_curves={}, notes={})
    config = SimpleNamespace(
        alignment=SimpleNamespace(h0=0.1e-6, approach_speed=2e-6, settle_time=0.25),
        cantilevers=SimpleNamespace(I=SimpleNamespace(k_n=K_N)))
    return SimpleNamespace(task=task, config=config, offload=offload, dt=DT,
                           setpoints={"motorized": [0.0, 0.0, -60 * NM]})


READING = SimpleNamespace(motorized=(0.0, 0.0, -60 * NM))
"""The tip pressed 0.1 µm below the synthetic descent's touch (40 nm)."""


def tick(retract: height.Retract, cmd=None) -> str | None:
    return retract(READING, None, cmd or SimpleNamespace(setpoint=[0.0] * 3), DT)


def retract(run) -> height.Retract:
    return height.Retract(LeafSpec("retract", "", actuator="motorized", tip="I"), run,
                          READING)


def test_a_retract_takes_its_fit_80_ticks_after_entry_having_fitted_nothing_on_it(
        monkeypatch):
    touch, curve = fit_approach(descent(12.5 * NM), high=height.CURVE_HIGH * A0, stiffness=K_N)
    fit = Counted(fit_approach)
    monkeypatch.setattr(height, "fit_approach", fit)
    offload = Offload()
    run = retract_run(offload)
    leaf = retract(run)
    assert fit.calls == 0, "the entry's tick fits nothing"
    assert leaf.target == pytest.approx(40 * NM, abs=1e-15), "provisional: h0 over the press"
    for n in range(1, 80):
        tick(leaf)
        offload.idle()
        assert fit.calls == 1 and run.task.amplitude_curves == {}, f"tick {n}: not due"
    tick(leaf)
    assert leaf.touch == touch and leaf.target == touch + 0.1e-6
    assert run.task.notes["touch_z_I"] == touch
    assert np.array_equal(run.task.amplitude_curves["I"].gaps, curve.gaps)


def test_a_retract_waiting_for_its_fit_stays_under_the_touch_and_does_not_settle():
    offload = Withheld()
    run = retract_run(offload)
    leaf = retract(run)
    cmd = SimpleNamespace(setpoint=[0.0] * 3)
    events = [tick(leaf, cmd) for _ in range(2000)]  # 0.5 s: risen and settled over
    assert "settled" not in events and run.task.amplitude_curves == {}
    assert cmd.setpoint[2] == pytest.approx(40 * NM, abs=1e-15), "held at the provisional"
    offload.back = True
    events = [tick(leaf, cmd) for _ in range(2000)]
    assert events[-1] == "settled" and cmd.setpoint[2] == leaf.touch + 0.1e-6
    assert leaf.touch == pytest.approx(40 * NM, abs=6 * NM)


# -- the calibration's play fit: taken on the tick the fitter on the tick finished on -------


SWEEP = sweep(0.2, 1.0e-6, 1.05, 2e-9, seed=3)
IDENTITY = AmplitudeCurve(np.array([0.0, 1.0]), np.array([0.0, 1.0]))
"""An amplitude curve whose gap is the amplitude: the samples' amplitudes are 0."""


def sweep_samples() -> np.ndarray:
    """The calibration's sweep record (command, readback, amplitude, time) of ``SWEEP``."""
    commands, positions, times, _ = SWEEP
    return np.column_stack([commands, positions, np.zeros_like(times), times])


def tick_fitter() -> PlayFitter:
    """The fitter the calibration ran on the tick, on the same data."""
    commands, positions, times, _ = SWEEP
    return PlayFitter(commands, positions, times, turn=float(commands[0]),
                      rising_before=False, max_span=0.9 * LEG)


def test_the_play_fit_is_computed_off_the_tick_and_taken_when_the_tick_fitter_was_done(
        monkeypatch):
    on_the_tick, ticks = tick_fitter(), 1
    while not on_the_tick.advance(calibrate.CANDIDATES):
        ticks += 1
    advance = Counted(PlayFitter.advance)
    monkeypatch.setattr(PlayFitter, "advance", lambda self, n: advance(self, n))
    built = Counted(PlayFitter.__init__)
    monkeypatch.setattr(PlayFitter, "__init__", lambda self, *a, **k: built(self, *a, **k))
    offload = Offload()
    stage = object.__new__(calibrate.Calibrate)
    stage.run = SimpleNamespace(offload=offload)
    stage.config = SimpleNamespace(leg=LEG)
    stage.samples, stage.count = sweep_samples(), len(SWEEP[0])
    stage.first, stage.curve = 0, IDENTITY
    stage.fit, stage.fit_ticks = None, 0
    stage._begin_fit()
    assert built.calls == advance.calls == 0, "the submitting tick sets up and fits nothing"
    offload.idle()
    assert built.calls == 1 and advance.calls == ticks
    done = [stage._fitted() for _ in range(ticks)]
    assert done == [False] * (ticks - 1) + [True]
    assert stage.fit == on_the_tick.result and stage.at_limit is on_the_tick.at_limit is False


# -- Tip I's sphere size: submitted on the leaf's entry, taken at contact ---------------------


def contact_run(offload: Offload) -> SimpleNamespace:
    points = np.array([[0.0, 0.1e-6], [0.02e-6, 0.3e-6], [0.0, 0.5e-6]])
    task = SimpleNamespace(couplings=SimpleNamespace(A_CP=0.1e-6), task=SimpleNamespace(
        sphere="s1"), contact_points={"I": (points, np.full(3, 0.2e-6))},
        amplitude_curves={}, notes={})
    scene = SimpleNamespace(radius=lambda name: 2.5e-6, radius_sigma=lambda name: 0.2e-6)
    config = SimpleNamespace(guide=SimpleNamespace(on_line=20e-9),
                             alignment=SimpleNamespace(h0=1e-6))
    return SimpleNamespace(task=task, scene=scene, config=config, offload=offload)


def contact_ticks(check, n: int, offload: Offload) -> list:
    reading = SimpleNamespace(motorized=(1e-6, 2e-6, 0.0), nanostage=(0.0, 0.0, 0.0))
    fired = []
    for k in range(n):
        sig = SimpleNamespace(tip_x=0.0, tip_y=0.0, grasp_line=0.0, amplitude=0.05e-6,
                              t=k * DT)
        fired.append(check(reading, sig))
        offload.idle()
    return fired


@pytest.fixture
def recorded(monkeypatch):
    """``sphere_size`` counted (its value a marker) and what ``aligned`` was handed."""
    size = Counted(lambda *inputs: ("size of", inputs))
    handed = []
    monkeypatch.setattr(guide, "sphere_size", size)
    monkeypatch.setattr(guide, "aligned", lambda run, tip, contact, motorized, given:
                        handed.append(given))
    return size, handed


def test_the_sphere_size_is_fitted_between_ticks_and_handed_to_the_alignment(recorded):
    size, handed = recorded
    offload = Offload()
    check = guide.full_contact(LeafSpec("guided", "", actuator="nanostage", tip="I"),
                               contact_run(offload))
    assert size.calls == 0, "the leaf's entry fits nothing"
    fired = contact_ticks(check, guide.STEADY, offload)
    assert size.calls == 1
    assert fired == [None] * (guide.STEADY - 1) + ["contact"], "as with the fit on the tick"
    assert handed[0][0] == "size of" and handed[0][1][2] == 1e-6, "Tip I's height: h0"


def test_contact_waits_for_a_sphere_size_not_yet_back(recorded):
    _, handed = recorded
    offload = Withheld()
    check = guide.full_contact(LeafSpec("guided", "", actuator="nanostage", tip="I"),
                               contact_run(offload))
    assert contact_ticks(check, 3 * guide.STEADY, offload) == [None] * (3 * guide.STEADY)
    offload.back = True
    assert contact_ticks(check, 1, offload) == ["contact"] and handed[0][0] == "size of"


def test_tip_II_fits_no_sphere_size(recorded):
    size, handed = recorded
    offload = Offload()
    check = guide.full_contact(LeafSpec("guided", "", actuator="piezotube", tip="II"),
                               contact_run(offload))
    assert contact_ticks(check, guide.STEADY, offload)[-1] == "contact"
    assert size.calls == 0 and handed == [None]


def test_the_three_fits_go_to_the_wall_clocks_helper_and_come_back_intact():
    """Sent, not computed in the loop's thread (a function not importable by name would
    be): each comes back as a direct call's result."""
    from dualtip.supervisor.estimation.sphere_size import sphere_size

    approach = descent(12.5 * NM)
    inputs = (*contact_run(None).task.contact_points["I"], 1e-6, 2.5e-6, 0.2e-6)
    offload = Offload()
    with offload.serving(helper=True):
        jobs = [offload.submit(height.fit_approach, approach, high=0.85 * A0, stiffness=K_N),
                offload.submit(calibrate.fit_play, sweep_samples(), 0, IDENTITY, 0.9 * LEG),
                offload.submit(sphere_size, *inputs)]
        for _ in range(10**7):  # a chunk an idle (offload.CHUNK), as the helper reads them
            if all(job.sent for job in jobs):
                break
            offload.idle()
        assert all(job.sent for job in jobs)
        while not all(offload.ready(job) for job in jobs):
            offload.idle()
    (touch, curve), (played, _, ticks), size = (job.result() for job in jobs)
    assert touch == fit_approach(approach, high=0.85 * A0, stiffness=K_N)[0]
    assert np.array_equal(curve.gaps, fit_approach(approach, high=0.85 * A0,
                                                   stiffness=K_N)[1].gaps)
    assert played == calibrate.fit_play(sweep_samples(), 0, IDENTITY, 0.9 * LEG)[0]
    assert ticks > 1
    assert size == sphere_size(*inputs)
