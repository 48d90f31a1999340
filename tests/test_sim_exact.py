"""The simulator's speed-ups are exact: a seeded run's ticks (every reading, the handle, the
command) are bit for bit those recorded before them (``tests/fixtures/ticks_pick_place.json``:
the SHA-256 of the ticks as float64, and the last tick in hex for a readable difference).
Retaken only when the simulator's behaviour changes on purpose."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from dualtip.plugins.sim import contacts
from dualtip.plugins.sim.world import Sphere
from dualtip.supervisor.run import RunOptions, prepare

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "fixtures" / "ticks_pick_place.json"
SECONDS = 8.0
"""s of simulated time recorded (the coarse approach into Tip I's exploration: ≈ 26 blocks of
the world's noise)."""


def recorded_ticks(seed: int = 1, seconds: float = SECONDS) -> np.ndarray:
    """One row a tick of ``protocols/pick_place.yaml`` at ``seed`` for ``seconds``: time,
    the four photodiode volts, both stages' readbacks, the handle, the force and the phase's
    set-point (m, V, N)."""
    rows: list[tuple] = []

    def observe(reading, sig, handle, cmd):
        rows.append((reading.t, reading.amplitude_I, reading.amplitude_II,
                     reading.deflection_I, reading.deflection_II, *reading.nanostage,
                     *reading.motorized, *handle, *cmd.force, *cmd.setpoint))

    run = prepare(RunOptions(protocol=ROOT / "protocols" / "pick_place.yaml", seed=seed,
                             max_time=seconds), observers=(observe,))
    run.loop.run()
    return np.array(rows, dtype=np.float64)


def fingerprint(ticks: np.ndarray) -> dict:
    return {"ticks": len(ticks), "sha256": hashlib.sha256(ticks.tobytes()).hexdigest(),
            "last": [float(v).hex() for v in ticks[-1]]}


def test_a_seeded_runs_ticks_are_bit_for_bit_those_recorded():
    assert fingerprint(recorded_ticks()) == json.loads(FIXTURE.read_text())


def _sphere(name, centre, radius):
    return Sphere(name, [float.fromhex(v) for v in centre], float.fromhex(radius), 0.1)


def _settle_every_iteration(sphere, others):
    """``contacts.seat`` as it was: every one of its iterations run."""
    c, radius = sphere.centre, sphere.radius
    contacts.separate(sphere, others)
    for _ in range(contacts._ITERATIONS):
        if c[2] <= radius:
            c[2] = radius
            contacts.separate(sphere, others, horizontal=True)
            return
        way = contacts._way_down(sphere, others)
        if way is None:
            return
        for axis in range(3):
            c[axis] += contacts.SETTLE_STEP * way[axis]
        for _ in range(4):
            if not contacts.separate(sphere, others):
                break


def _pocket():
    """protocols/pyramid.yaml (seed 1): sphere 4 released above the first layer, where it
    rattles in the pocket in a 40-iteration cycle."""
    top = _sphere("s4", ["-0x1.e2cb1e6e515e8p-22", "-0x1.cecd1aeb6cea0p-22",
                         "0x1.c074eaeb29586p-18"], "0x1.55a9d38d04eb8p-19")
    layer = [_sphere("s1", ["-0x1.7dde00d62e500p-26", "0x1.8cd67fc0e96b0p-19",
                            "0x1.663836fb969f9p-19"], "0x1.663836fb969f9p-19"),
             _sphere("s2", ["0x1.69519f74d3eccp-19", "-0x1.d360b939e4332p-20",
                            "0x1.69f368d4f0700p-19"], "0x1.69f368d4f0700p-19"),
             _sphere("s3", ["-0x1.46b1c4261ac3ep-19", "-0x1.9f496ec21b7c6p-20",
                            "0x1.34b39af7df100p-19"], "0x1.34b39af7df100p-19")]
    return top, layer


def test_seat_leaves_a_cycle_where_running_every_iteration_leaves_it():
    top, layer = _pocket()
    reference, reference_layer = _pocket()
    _settle_every_iteration(reference, reference_layer)
    contacts.seat(top, layer)
    assert top.centre == reference.centre
    assert top.centre == [float.fromhex(v) for v in (
        "-0x1.1f1853c10eb94p-21", "-0x1.c1ea3ad350739p-22", "0x1.bbc68d79d36bap-18")]


def test_seat_onto_the_substrate_and_onto_one_sphere_as_every_iteration_does():
    for start in ([0.0, 0.0, 10e-6], [0.3e-6, 0.2e-6, 12e-6]):
        ball, ref = (Sphere("a", list(start), 2e-6, 0.1) for _ in range(2))
        base = [Sphere("b", [0.5e-6, 0.0, 2.5e-6], 2.5e-6, 0.1)]
        ref_base = [Sphere("b", [0.5e-6, 0.0, 2.5e-6], 2.5e-6, 0.1)]
        contacts.seat(ball, base)
        _settle_every_iteration(ref, ref_base)
        assert ball.centre == ref.centre
        assert ball.centre[2] == pytest.approx(2e-6), "rolled off onto the substrate"
