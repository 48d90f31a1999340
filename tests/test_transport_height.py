"""A task's ``transport_height``: ``k_z`` set at the pull-off from the measured residual
force (Eq. 10's equilibrium), so the assisted transport rides at the height asked."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dualtip.plugins.couplings.assist_z import AssistZ
from dualtip.supervisor.inputs.yaml_lines import InputError
from dualtip.supervisor.run import RunOptions, prepare
from dualtip.supervisor.tick.signals import Signals
from pickplace_fixtures import PROTOCOL, RIG, SIM, aligned_run, configs


def test_an_identified_k_z_replaces_the_coupling_s_own():
    rig, _ = configs()
    law = AssistZ(rig.couplings, "z")
    sig = Signals(force=-1.25e-6, grip_offset=-1e-6, tip_z=0.6e-6, pull_off_height=0.4e-6)
    assert law(sig, 1e-3) == pytest.approx(0.625 - rig.couplings.k_z * 0.2e-6)
    sig.transport_stiffness = 1e5
    assert law(sig, 1e-3) == pytest.approx(0.625 - 1e5 * 0.2e-6)


@pytest.mark.parametrize(("height", "seed"), [pytest.param("3 um", 1, id="3um"),
                                              pytest.param("1.5 um", 2, id="1.5um")])
def test_the_transport_rides_within_10_percent_of_the_height_asked(tmp_path, monkeypatch,
                                                                   height, seed):
    run = aligned_run(tmp_path, monkeypatch, seed=seed, transport_height=height)
    heights = []
    run.loop.observers.append(
        lambda reading, sig, handle, cmd: heights.append(sig.tip_z)
        if run.supervisor.state.endswith("pickplace.D") else None)
    run.loop.run()
    task = run.supervisor.run.task
    asked = float(height.split()[0]) * 1e-6
    residual = task.notes["F_res"]
    assert residual < 0, "the residual bend is attractive"
    alpha_f = task.couplings.alpha_f_assist
    assert task.transport_stiffness == pytest.approx(
        alpha_f * -residual / (asked - task.pull_off_height))
    held = np.array(heights[len(heights) // 2:])
    assert len(held) > 500
    assert held.mean() == pytest.approx(asked, rel=0.10)
    assert task.outcome == "placed"


def test_a_height_below_the_pull_off_gets_the_stiffest_spring(tmp_path, monkeypatch):
    run = aligned_run(tmp_path, monkeypatch, transport_height="10 nm")
    loop, sup, clock = run.loop, run.supervisor, run.setup.clock
    loop.start()
    deadline = clock.now()
    while math.isnan(sup.run.task.transport_stiffness) and deadline < 60.0:
        loop.tick()
        deadline += loop.dt
        clock.wait_until(deadline)
    assert sup.run.task.transport_stiffness == run.loaded.rig.pick_place.k_z_range[1]


def test_k_z_and_transport_height_together_are_refused(tmp_path):
    path = tmp_path / "both.yaml"
    path.write_text(PROTOCOL.format(rig=RIG, sim=SIM, seed=1, overrides="{}",
                                    feedback="assist",
                                    extra=", k_z: 1e5 N/m, transport_height: 3 um"))
    with pytest.raises(InputError, match="k_z or transport_height"):
        prepare(RunOptions(protocol=path))
