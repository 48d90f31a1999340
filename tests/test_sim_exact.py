"""The simulator's speed-ups are exact: a seeded run's ticks (every reading, the handle, the
command) are bit for bit those recorded before them (``tests/fixtures/ticks_pick_place.json``:
the SHA-256 of the ticks as float64, and the last tick in hex for a readable difference).
Retaken only when the simulator's behaviour changes on purpose."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from dualtip.supervisor.run import RunOptions, prepare

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "fixtures" / "ticks_pick_place.json"
SECONDS = 20.0
"""s of simulated time recorded (coarse approach, both alignments)."""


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
