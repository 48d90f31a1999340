"""The conformance checks as pytest tests, for a lab's own rig adapter.

Subclass ``RigConformance`` in a test module and give it two fixtures::

    import pytest
    from dualtip.supervisor.testing import RigConformance

    class TestMyRig(RigConformance):
        @pytest.fixture
        def rig_config(self):
            return load_model(RigConfig, "config/rig.yaml")

        @pytest.fixture
        def rig_setup(self, rig_config):
            setup = my_adapter(rig_config, SetupRequest(sim_path=None, scene=None, seed=0))
            yield setup
            if setup.close is not None:
                setup.close()

Each test builds a fresh setup and runs one check of ``dualtip.supervisor.testing.checks``
(the same ``dualtip check --rig NAME`` prints); a FAIL fails the test with its detail.
"""

from __future__ import annotations

from dualtip.supervisor.testing.checks import (
    Bench,
    Outcome,
    capabilities,
    hold,
    limits,
    move,
    reads,
    spring,
    zero_force,
)

__all__ = ["RigConformance"]


def _passes(outcome: Outcome) -> None:
    assert outcome.passed, f"{outcome.check}: {outcome.detail}"


class RigConformance:
    """Pytest tests every rig adapter must pass (fixtures ``rig_config``, ``rig_setup``)."""

    def test_capabilities(self, rig_setup, rig_config):
        _passes(capabilities(Bench(rig_setup, rig_config)))

    def test_reads_arrive_at_the_rate_and_fresh(self, rig_setup, rig_config):
        _passes(reads(Bench(rig_setup, rig_config)))

    def test_nanostage_moves_and_reads_back(self, rig_setup, rig_config):
        _passes(move(Bench(rig_setup, rig_config), "nanostage"))

    def test_motorized_stage_moves_and_reads_back(self, rig_setup, rig_config):
        _passes(move(Bench(rig_setup, rig_config), "motorized"))

    def test_piezotube_takes_a_move(self, rig_setup, rig_config):
        _passes(move(Bench(rig_setup, rig_config), "piezotube"))

    def test_zero_force(self, rig_setup, rig_config):
        _passes(zero_force(Bench(rig_setup, rig_config)))

    def test_gentle_spring(self, rig_setup, rig_config):
        _passes(spring(Bench(rig_setup, rig_config)))

    def test_stop_holds(self, rig_setup, rig_config):
        _passes(hold(Bench(rig_setup, rig_config)))

    def test_limits_refused(self, rig_setup, rig_config):
        _passes(limits(Bench(rig_setup, rig_config)))
