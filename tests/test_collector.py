"""``IdleCollector``: the garbage collector is off while the loop ticks and collects only
between ticks, when there is room or too much is waiting."""

from __future__ import annotations

import gc
import math
import weakref

import pytest
from dualtip.supervisor.run import RunOptions, prepare
from dualtip.supervisor.tick.collector import IdleCollector
from fakes import PROTOCOL


class _Node:
    def __init__(self):
        self.me = self  # a cycle: only the collector frees it


def _cyclic_garbage(count: int) -> weakref.ref:
    """``count`` unreachable cycles; a weak reference to the first."""
    first = _Node()
    ref = weakref.ref(first)
    del first
    for _ in range(count - 1):
        _Node()
    return ref


@pytest.fixture
def thresholds():
    saved = gc.get_threshold()
    gc.set_threshold(100, 10, 10)
    yield
    gc.set_threshold(*saved)


def test_inside_the_collector_is_off_and_the_heap_frozen_and_both_restored(thresholds):
    assert gc.isenabled()
    with IdleCollector():
        assert not gc.isenabled()
        assert gc.get_freeze_count() > 0
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_garbage_waits_for_room_between_ticks_then_is_collected(thresholds):
    with IdleCollector(slack=1e-3, backlog=1000) as collector:
        ref = _cyclic_garbage(300)
        collector.idle(0.2e-3)
        assert ref() is not None and collector.collections == 0, "no room: nothing collected"
        collector.idle(math.inf)
        assert ref() is None and collector.collections == 1


def test_too_much_waiting_garbage_is_collected_even_without_room(thresholds):
    with IdleCollector(slack=1e-3, backlog=2) as collector:
        few = _cyclic_garbage(150)
        collector.idle(0.0)
        assert few() is not None, "1.5 thresholds waiting: below the backlog of 2"
        many = _cyclic_garbage(100)
        collector.idle(0.0)
        assert few() is None and many() is None and collector.collections == 1


def test_below_the_threshold_nothing_is_collected(thresholds):
    with IdleCollector() as collector:
        ref = _cyclic_garbage(10)
        collector.idle(math.inf)
        assert ref() is not None and collector.collections == 0


def test_loop_run_ticks_with_the_collector_off_and_restores_it():
    seen = []
    run = prepare(RunOptions(protocol=PROTOCOL, rig="null", max_time=0.05),
                  observers=(lambda *_: seen.append(gc.isenabled()),))
    run.loop.run()
    assert len(seen) >= 50 and not any(seen)
    assert gc.isenabled() and gc.get_freeze_count() == 0
