"""``Loop.run``: the collector is kept out of the loop, from the first reading on."""

import gc
import math
from pathlib import Path

from dualtip.supervisor.run import RunOptions, prepare

PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "pick_place.yaml"


def test_run_freezes_the_heap_before_the_first_reading_and_unfreezes_after():
    run = prepare(RunOptions(protocol=PROTOCOL, rig="null",
                             max_time=0.05))
    frozen = []

    class NotingTheFreeze:
        def __init__(self, rig):
            self._rig = rig

        def read(self):
            frozen.append(gc.get_freeze_count() > 0)
            return self._rig.read()

        def __getattr__(self, name):
            return getattr(self._rig, name)

    run.setup.rig = NotingTheFreeze(run.setup.rig)
    stats = run.loop.run()
    assert stats.ticks == 50 and len(frozen) == 50  # the start sample is tick 0's
    assert all(frozen)
    assert gc.get_freeze_count() == 0


def test_each_tick_is_followed_by_the_idlers_given_no_limit_on_a_virtual_clock():
    run = prepare(RunOptions(protocol=PROTOCOL, rig="null", max_time=0.01))
    seen = []
    run.loop.observers.append(lambda reading, sig, handle, cmd: seen.append("tick"))
    run.loop.idlers.append(seen.append)
    stats = run.loop.run()
    assert stats.ticks == 10 and seen == ["tick", math.inf] * 10
