"""The coarse ``calibrate`` leaf: the piezotube identified against the nanostage on the
simulated rig, whose tube differs from rig.yaml's model; the compensation then uses it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from dualtip.plugins.sim.stages import Piezotube
from dualtip.supervisor.run import RunOptions, prepare

ROOT = Path(__file__).resolve().parent.parent
H0 = 550e-9


def _protocol(tmp_path: Path, sim: dict, rig: dict | None = None, seed: int = 1) -> Path:
    """pick_place.yaml with ``sim`` overriding sim.yaml; the sim's constants are rig.yaml's
    (``calibration_spread: 0``) unless ``sim`` says otherwise, so that the tube's truth is
    what each test prescribes."""
    sim = {"calibration_spread": 0, **sim}
    document = yaml.safe_load((ROOT / "protocols" / "pick_place.yaml").read_text())
    document.update(rig=str(ROOT / "config" / "rig.yaml"), sim=str(ROOT / "config" / "sim.yaml"),
                    sim_overrides=sim, rig_overrides=rig or {}, seed=seed)
    path = tmp_path / "calibrate.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def _tube_gain(monkeypatch, gain: float) -> None:
    """The simulated tube moves ``gain`` m per commanded m (rig.yaml says 1)."""
    step = Piezotube.step

    def scaled(self, dt):
        step(self, dt)
        for axis in range(3):
            self.position[axis] *= gain

    monkeypatch.setattr(Piezotube, "step", scaled)


def _run_until(run, done, limit: float = 60.0, observe=None):
    loop, clock = run.loop, run.setup.clock
    loop.start()
    deadline = clock.now()
    while not done() and not run.supervisor.finished and deadline < limit:
        loop.tick()
        if observe is not None:
            observe()
        deadline += loop.dt
        clock.wait_until(deadline)


def test_the_tube_s_hysteresis_span_and_gain_are_identified_and_compensated(tmp_path,
                                                                            monkeypatch):
    """Sim: width 0.13, span 1.2 µm, gain 1.04 against rig.yaml's 0.10, 1 µm, 1. The sweep
    takes under 2 s, Tip II stays clear of the sphere and never touches the substrate, and
    ends h0 above it; the compensation uses what was found."""
    _tube_gain(monkeypatch, 1.04)
    run = prepare(RunOptions(protocol=_protocol(
        tmp_path, {"piezotube": {"hysteresis": 0.13, "hysteresis_span": "1.2 um"}})))
    world, sup = run.evaluator.world, run.supervisor
    clearance = []

    def observe():
        if sup.state.endswith("coarse.calibrate"):
            gap = world.tip_in_sample("II")[2]
            x, y, z = world.tip_in_sample("II")
            c = world.spheres[0].centre
            to_sphere = np.linalg.norm(np.subtract((x, y, z), c)) - world.spheres[0].radius
            clearance.append((gap, to_sphere))

    _run_until(run, lambda: sup.state.endswith("coarse.lowerI"), observe=observe)
    entry = run.supervisor.run.calibration["piezotube"]
    assert entry["applied"], entry
    assert entry["hysteresis"] == pytest.approx(0.13, abs=0.01)
    assert entry["span_m"] == pytest.approx(1.2e-6, abs=30e-9)
    assert entry["gain"] == pytest.approx(1.04, abs=0.005)
    assert run.supervisor.run.piezotube.model == (entry["hysteresis"], entry["span_m"],
                                                  entry["gain"])
    times = [t for t, _, _, dest in run.events if dest.endswith(("calibrate", "lowerI"))]
    assert times[1] - times[0] < 2.0
    gaps = np.array(clearance)
    assert gaps[:, 0].min() > 50e-9, "Tip II never touched the substrate"
    assert gaps[:, 1].min() > 1e-6, "Tip II kept clear of the sphere"
    assert world.tip_in_sample("II")[2] == pytest.approx(H0, abs=30e-9)


def test_a_tube_whose_span_the_sweep_cannot_reach_keeps_rig_yaml_s_model(tmp_path):
    """Legs of 1 µm for a 1.4 µm span: the play never saturates, the fit is refused."""
    run = prepare(RunOptions(protocol=_protocol(
        tmp_path, {"piezotube": {"hysteresis": 0.13, "hysteresis_span": "1.4 um"}},
        rig={"calibration": {"leg": "1 um"}})))
    _run_until(run, lambda: run.supervisor.state.endswith("coarse.lowerI"))
    entry = run.supervisor.run.calibration["piezotube"]
    assert entry["refused"] and not entry["applied"]
    assert run.supervisor.run.piezotube.model == (0.10, 1e-6, 1.0)
    assert run.evaluator.world.tip_in_sample("II")[2] == pytest.approx(H0, abs=60e-9)


def _alignment_II(tmp_path, sim: dict, rig: dict | None = None) -> float:
    """Tip II's y distance from the sphere's centre when contact was confirmed (m)."""
    run = prepare(RunOptions(protocol=_protocol(tmp_path, sim, rig)))
    world = run.evaluator.world
    _run_until(run, lambda: (0, "II") in world.alignment)
    return world.alignment[(0, "II")]


@pytest.mark.parametrize("hysteresis", [pytest.param(0.13, id="30%-off"),
                                        pytest.param(0.30, id="3x")])
def test_tip_II_aligns_within_60_nm_when_the_tube_is_not_rig_yaml_s(tmp_path, hysteresis):
    assert _alignment_II(tmp_path, {"piezotube": {"hysteresis": hysteresis}}) < 60e-9


def test_without_the_identification_a_3x_hysteresis_misaligns_tip_II(tmp_path):
    """The same run compensating with rig.yaml's model: the identification is what helps."""
    error = _alignment_II(tmp_path, {"piezotube": {"hysteresis": 0.30}},
                          {"calibration": {"enabled": False}})
    assert error > 60e-9
