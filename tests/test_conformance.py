"""The conformance suite (``dualtip.supervisor.testing.RigConformance``) on our adapters —
``sim``, ``null``, ``replay`` and the hardware adapters on stand-ins of their vendor
libraries — and the checks failing where an adapter breaks what the supervisor assumes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from dualtip.plugins.null.adapter import make_setup as null_setup
from dualtip.plugins.replay.adapter import make_setup as replay_setup
from dualtip.plugins.sim.setup import make_setup
from dualtip.supervisor.cli.main import main
from dualtip.supervisor.inputs.protocol import Scene, SphereSpec
from dualtip.supervisor.registry import SetupRequest, build_registry
from dualtip.supervisor.rig import split_built
from dualtip.supervisor.testing import Bench, RigConformance, run_checks
from dualtip.supervisor.testing.checks import hold, move, reads, spring
from fakes import FakeClock
from hardware_fakes import (
    DIODE_CHANNELS,
    NANOSTAGE_PI,
    TUBE_CHANNELS,
    FakeOmega,
    FakePIController,
    daq_modules,
    free_tips_daq,
    install,
    omega_modules,
    pi_modules,
    with_hardware,
)

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / "config" / "sim.yaml"
SCENE = Scene(spheres=[SphereSpec(id="s1", position=(0.0, 0.0), radius=2.5e-6)])


def sim_setup(rig_config, setup_request):
    """The sim adapter's ``Setup`` (its evaluator is for scoring runs, not for the checks)."""
    setup, _ = make_setup(rig_config, setup_request)
    return setup


def request(argument=None, **options) -> SetupRequest:
    return SetupRequest(sim_path=SIM, scene=SCENE, seed=1, argument=argument,
                        options={"tasks": (), **options})


@pytest.fixture
def closing():
    """Close what a test built (its devices), whatever happens."""
    built = []
    yield built.append
    for setup in built:
        if setup.close is not None:
            setup.close()


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("conformance") / "run.h5"
    assert main(["run", str(ROOT / "protocols" / "pick_place.yaml"), "--record", str(path),
                 "--max-time", "3"]) == 1
    return path


class TestSim(RigConformance):
    @pytest.fixture
    def rig_setup(self, rig_config):
        return sim_setup(rig_config, request())


class TestNull(RigConformance):
    @pytest.fixture
    def rig_setup(self, rig_config):
        return null_setup(rig_config, request())


class TestReplay(RigConformance):
    @pytest.fixture
    def rig_setup(self, rig_config, recording):
        return replay_setup(rig_config, request(str(recording)))


@pytest.fixture
def devices(monkeypatch):
    omega, controller, daq = FakeOmega(), FakePIController(), free_tips_daq()
    install(monkeypatch, omega_modules(omega))
    install(monkeypatch, pi_modules({NANOSTAGE_PI["connection"]["host"]: controller}))
    install(monkeypatch, daq_modules(daq))
    return omega, controller, daq


def composite(rig_config, chain: str, closing):
    from dualtip.plugins.composite.assemble import assemble

    rig = with_hardware(rig_config, roles={"haptic": "omega"},
                        pi={"nanostage": NANOSTAGE_PI},
                        daq={"photodiodes": DIODE_CHANNELS, "piezotube": TUBE_CHANNELS})
    setup, _ = split_built(assemble(rig, request(chain, registry=build_registry(),
                                                 wall_clock=FakeClock(realtime=True))))
    closing(setup)
    return setup


class TestDevicesOnStandIns(RigConformance):
    """The Omega, the PI nanostage and the DAQ on their stand-ins; null serves the rest."""

    @pytest.fixture
    def rig_setup(self, rig_config, devices, closing):
        return composite(rig_config, "omega+pi+daq+null", closing)


class TestRealHandleOnTheSimulatedRig(RigConformance):
    @pytest.fixture
    def rig_setup(self, rig_config, devices, closing):
        return composite(rig_config, "omega+sim", closing)


def test_every_check_runs_and_passes_on_the_stand_ins(rig_config, devices, closing):
    outcomes = run_checks(composite(rig_config, "omega+pi+daq+null", closing), rig_config)
    assert [(o.check, o.status) for o in outcomes] == [
        ("capabilities", "pass"), ("reads", "pass"), ("move nanostage", "pass"),
        ("move motorized", "skip"), ("move piezotube", "skip"), ("zero force", "pass"),
        ("spring", "pass"), ("stop and hold", "pass"), ("limits", "pass")]
    assert "within the device range of nanostage" in outcomes[-1].detail
    assert "haptic: omega.3; nanostage: (c)2024 Physik Instrumente" in outcomes[0].detail
    assert devices[1].halts >= 1 and devices[0].forces[-1] == (0.0, 0.0, 0.0)


# -- the checks fail where an adapter breaks the supervisor's assumptions ----------------------


def test_a_readback_of_the_wrong_sign_fails_the_move_check(rig_config):
    setup = sim_setup(rig_config, request())
    honest = setup.rig.read

    def mirrored():
        reading = honest()
        reading.nanostage[0] = -reading.nanostage[0]
        return reading

    setup.rig.read = mirrored
    outcome = move(Bench(setup, rig_config), "nanostage")
    off = float(re.search(r"read back within ([\d.]+) nm", outcome.detail).group(1))
    assert outcome.status == "FAIL" and off == pytest.approx(20.0, abs=0.5)


def test_a_stage_that_creeps_after_stop_fails_the_hold_check(rig_config):
    setup, evaluator = make_setup(rig_config, request())
    rig, stopped, nanostage = setup.rig, [], evaluator.world.nanostage
    read, stop = rig.read, rig.stop

    def creeping():
        if stopped:
            nanostage.setpoint[2] += 0.1e-9
        return read()

    rig.read, rig.stop = creeping, lambda: (stop(), stopped.append(True))
    outcome = hold(Bench(setup, rig_config))
    assert outcome.status == "FAIL" and "nanostage drifted 8" in outcome.detail


def test_a_handle_rendering_half_the_force_fails_the_spring_check(rig_config, devices,
                                                                  closing):
    omega = devices[0]
    setup = composite(rig_config, "omega+sim", closing)
    omega.max_force = 0.05
    outcome = spring(Bench(setup, rig_config))
    assert outcome.status == "FAIL" and "rendered within 0.05" in outcome.detail


def test_samples_that_stop_arriving_fail_the_reads_check(rig_config):
    setup = null_setup(rig_config, request())
    setup.rig.read = lambda sample=setup.rig.sample: sample
    outcome = reads(Bench(setup, rig_config))
    assert outcome.status == "FAIL" and "199 stale" in outcome.detail


def test_a_device_fault_fails_the_reads_check_with_its_reason(rig_config, devices, closing):
    setup = composite(rig_config, "omega+pi+daq+null", closing)
    devices[2].timeout_at = devices[2].reads + 10
    outcome = reads(Bench(setup, rig_config))
    assert outcome.status == "FAIL"
    assert outcome.detail == ("device fault: NI-DAQmx: reading the photodiodes: Some or all of "
                              "the samples requested have not yet been acquired.")


def test_an_adapter_that_raises_fails_its_check_by_name(rig_config):
    setup = null_setup(rig_config, request())

    def broken(*args):
        raise RuntimeError("controller gone")

    setup.rig.stop = broken
    outcomes = {o.check: o for o in run_checks(setup, rig_config)}
    assert outcomes["stop and hold"].status == "FAIL"
    assert outcomes["stop and hold"].detail == "RuntimeError: controller gone"
    assert outcomes["reads"].status == "pass"
