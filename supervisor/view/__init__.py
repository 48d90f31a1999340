"""The live 3-D view of a run in the browser (``dualtip run … --view``; docs/view.md).

``snapshot`` samples what the supervisor believes (and, asked for, the simulator's truth),
``scene`` turns a snapshot into scene nodes and panel text (plain data, testable without a
browser), ``server`` draws them with viser from the view's own thread, ``pacing`` holds a
simulated run to the wall clock, ``session`` ties them to the command line. viser is the
optional extra ``view`` and is imported only when a view is asked for.
"""

from __future__ import annotations

import importlib.util

__all__ = ["MISSING_EXTRA", "viser_installed"]

MISSING_EXTRA = "needs the optional extra 'view': pip install 'dualtip[view]'"
"""What ``--view`` says, and exits 2, when viser is not installed."""


def viser_installed() -> bool:
    """Whether the ``view`` extra (viser) can be imported."""
    return importlib.util.find_spec("viser") is not None
