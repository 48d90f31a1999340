"""The loop's process's native thread pools (BLAS, OpenMP) held to one thread while it
ticks, and what the fits import lazily imported before the first tick.

The fits' array operations (the guide's, an approach's curve, the piezotube's play, a
sphere's size: off the tick, but in the loop's thread between ticks on a virtual clock,
``dualtip.supervisor.tick.offload``) are small; split over worker threads on a
shared machine they wait for those threads to be scheduled: an SVD of a 200 × 100 matrix
took 84 ms at the median and 2 s at worst with OpenBLAS's two threads at a load of 5 on 2
cores, 2.2 ms (6.6 ms at worst) on one. A real-time loop's workers would not even share its
scheduling. So ``Loop.run`` runs with ``single_threaded()``.

A thread beside the loop (the recorder's writer, flushing once a second) holds the
interpreter's lock while its Python runs; the loop, woken for its deadline, waits for the lock
until that thread is made to drop it — after the switch interval, 5 ms by default: at 1 kHz
`bench loop --record` blamed 6–55 overruns in 5 s on the writer. ``short_switches()`` holds
the interval to ``SWITCH_INTERVAL`` while the loop runs on the wall clock.

The fits import SciPy lazily (``dualtip validate`` and ``--help`` stay fast); imported on a
tick, the first one cost 0.3 s (a phase entry that fitted the approach). ``import_fits()``
imports them when a run is prepared (``dualtip.supervisor.run.prepare``: before the loop
starts, and before its signal handlers, so a Ctrl-C then is the ordinary one).
"""

from __future__ import annotations

import contextlib
import importlib

__all__ = ["FIT_MODULES", "SWITCH_INTERVAL", "import_fits", "short_switches", "single_threaded"]

FIT_MODULES = ("scipy.optimize", "scipy.interpolate", "scipy.linalg")
"""What the estimators (``dualtip.supervisor.estimation``) import when they first fit."""
SWITCH_INTERVAL = 1e-4
"""s: the interpreter's switch interval while a loop runs on the wall clock: how long another
thread holding the interpreter's lock (the recorder's writer, the view's sampler) keeps it
once the woken loop asks for it (Python's default: 5 ms)."""


def import_fits() -> None:
    """Import ``FIT_MODULES`` now (a no-op once imported)."""
    for name in FIT_MODULES:
        importlib.import_module(name)


@contextlib.contextmanager
def single_threaded():
    """While the block runs, every native thread pool of the process has one thread."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        yield


@contextlib.contextmanager
def short_switches(interval: float = SWITCH_INTERVAL):
    """While the block runs, the interpreter's switch interval is ``interval`` s."""
    import sys

    previous = sys.getswitchinterval()
    sys.setswitchinterval(interval)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)
