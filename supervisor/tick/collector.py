"""The garbage collector kept out of the tick: off while the loop runs, run between ticks.

``with IdleCollector() as collector:`` collects once and freezes the set-up's heap (so no
later collection walks it), then disables automatic collection: a collection can no longer
start inside a tick (a young one costs tens of µs, an old one milliseconds). Between two
ticks the loop calls ``collector.idle(spare)`` with the time left before the next tick (s):
once as many objects are waiting as would have started an automatic collection, the oldest
generation due is collected — if ``spare`` leaves room for it (``slack``), or, however
little time is left, once ``backlog`` times that many wait (so cyclic garbage stays
bounded on a loop that never has room). On a virtual clock the loop passes ``math.inf``:
the collection runs as soon as it is due, as the automatic one would. Leaving restores the
collector as it was and unfreezes the heap.
"""

from __future__ import annotations

import gc

__all__ = ["IdleCollector"]

SLACK = 0.5e-3
"""s: the spare time a collection between ticks may use (a young one takes ≈ 20–100 µs)."""
BACKLOG = 20
"""How many automatic thresholds of waiting objects force a collection without room."""


class IdleCollector:
    """Automatic garbage collection replaced by collections between ticks (module doc)."""

    __slots__ = ("_backlog", "_enabled", "_slack", "_thresholds", "collections")

    def __init__(self, slack: float = SLACK, backlog: int = BACKLOG):
        self._slack = slack
        self._backlog = backlog
        self._thresholds = gc.get_threshold()
        self._enabled = gc.isenabled()
        self.collections = 0
        """Collections run by `idle`."""

    def __enter__(self) -> IdleCollector:
        self._thresholds = gc.get_threshold()
        self._enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        return self

    def __exit__(self, *exc) -> None:
        if self._enabled:
            gc.enable()
        gc.unfreeze()

    def idle(self, spare: float) -> None:
        """Between ticks, ``spare`` s before the next: collect if due and there is room."""
        young, middle, old = gc.get_count()
        t0, t1, t2 = self._thresholds
        if t0 <= 0 or young < t0:
            return
        if spare < self._slack and young < self._backlog * t0:
            return
        generation = 2 if (middle >= t1 and old >= t2) else 1 if middle >= t1 else 0
        gc.collect(generation)
        self.collections += 1
