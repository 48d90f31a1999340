"""The simulated operator's reaction: a behaviour prepares while its prompt is read (in
the wait's second half, not on the prompt's first ticks), then starts after the reaction
time; the draws and looks it will take are made ready in between."""

from __future__ import annotations

from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import pytest
from dualtip.plugins.sim.handle import SimHandle
from dualtip.plugins.sim.operator.core import BEHAVIOURS, READY_AFTER, Behaviour, SimOperator

DT = 1e-3
REACTION = 0.1


class Journal(Behaviour):
    """Notes the ticks on which it is prepared and started."""

    log: ClassVar[list[tuple[str, int]]] = []

    def prepare(self, op):
        self.log.append(("prepare", op.ticks))

    def start(self, op):
        super().start(op)
        self.log.append(("start", op.ticks))


class Eyes:
    """A microscope that counts its top-ups."""

    def __init__(self):
        self.top_ups = 0

    def top_up(self):
        self.top_ups += 1


def operator(reaction: float) -> SimOperator:
    handle = SimHandle(mass=0.2, damping=2.0, workspace=(0.05, 0.05, 0.05), force_limit=3.0)
    habits = SimpleNamespace(reaction_time=reaction, stiffness=300.0, damping=8.0)
    op = SimOperator(handle=handle, microscope=Eyes(), controls=None,
                     tasks=[{"sphere": "s1"}], scene={}, habits=habits, alpha_d=5e-4,
                     rng=np.random.default_rng([1, 3]))
    op.ticks = 0
    return op


def run(op: SimOperator, ticks: int) -> None:
    for _ in range(ticks):
        op.ticks += 1
        op.step(DT)


@pytest.fixture
def journal(monkeypatch):
    monkeypatch.setitem(BEHAVIOURS, "journal", Journal)
    monkeypatch.setattr(Journal, "log", [])
    return Journal.log


def test_a_behaviour_is_prepared_in_the_waits_second_half_then_started(journal):
    op = operator(REACTION)
    op.show("journal", "do it")
    run(op, 150)
    (kind, prepared), (kind2, started) = journal
    assert (kind, kind2) == ("prepare", "start")
    assert prepared == pytest.approx(READY_AFTER * REACTION / DT, abs=1)
    assert started == pytest.approx(REACTION / DT, abs=1)
    assert 0 < op.microscope.top_ups < started - prepared, "top-ups after the preparing tick"


def test_a_reaction_too_short_to_wait_still_prepares_before_it_starts(journal):
    op = operator(DT)
    op.show("journal", "do it")
    run(op, 3)
    assert journal == [("prepare", 1), ("start", 1)]
    assert op.microscope.top_ups == 0
