"""Shared fixtures: the shipped configuration and a simulated world built from it."""

from __future__ import annotations

import contextlib
import copy
import io
import json
from pathlib import Path

import pytest
from dualtip.plugins.sim.config import SimConfig
from dualtip.plugins.sim.world import Sphere, World
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from pickplace_fixtures import NOMINAL

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def rig_config() -> RigConfig:
    return load_model(RigConfig, ROOT / "config" / "rig.yaml")


@pytest.fixture(scope="session")
def sim_config() -> SimConfig:
    """The nominal simulator for tests of its physics: sim.yaml with the truth at the map
    and the constants at rig.yaml's (``map_error`` and ``calibration_spread`` 0)."""
    return load_model(SimConfig, ROOT / "config" / "sim.yaml", NOMINAL)


@pytest.fixture
def quiet_sim(sim_config) -> SimConfig:
    """The simulator without noise or drift, for exact geometric checks."""
    return sim_config.model_copy(update={
        "tapping": sim_config.tapping.model_copy(update={"noise": 0.0}),
        "sample_drift": 0.0,
        "piezotube": sim_config.piezotube.model_copy(update={"drift": 0.0}),
    })


def _world(rig_config, sim_config, spheres=(("s1", (0.0, 0.0), 2.5e-6),), seed=0) -> World:
    return World(rig_config, sim_config,
                 [Sphere(i, [x, y, r], r, 0.07) for i, (x, y), r in spheres], seed=seed)


@pytest.fixture
def make_world():
    """Factory: a world with spheres ``(id, (x, y), radius)`` resting on the substrate."""
    return _world


@pytest.fixture(scope="session")
def cli_run():
    """``dualtip run PROTOCOL [OPTIONS] --json`` in this process, run once per argument list
    for the whole session (several test modules check the same shipped runs): returns
    ``(exit status, summary, stderr)``, the summary a fresh copy for each caller.
    ``PROTOCOL`` is a file name in ``protocols/``."""
    from dualtip.supervisor.cli.main import main

    done: dict[tuple[str, ...], tuple[int, dict, str]] = {}

    def run(protocol: str, *options: str) -> tuple[int, dict, str]:
        key = (protocol, *options)
        if key not in done:
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                status = main(["run", str(ROOT / "protocols" / protocol), "--json", *options])
            done[key] = (status, json.loads(out.getvalue().strip().splitlines()[-1]),
                         err.getvalue())
        status, summary, stderr = done[key]
        return status, copy.deepcopy(summary), stderr

    return run


@pytest.fixture(scope="session")
def recorded_pick_place(tmp_path_factory) -> Path:
    """A recording of ``protocols/pick_place.yaml`` on the simulated rig (≈ 9 s, made once)."""
    from dualtip.supervisor.cli.main import main

    path = tmp_path_factory.mktemp("recorded") / "pick_place.h5"
    protocol = Path(__file__).resolve().parent.parent / "protocols" / "pick_place.yaml"
    assert main(["run", str(protocol), "--record", str(path), "--quiet"]) == 0
    return path
