"""Built-in event sources (detectors), registered like any third-party plugin.

A detector factory is called as ``factory(spec, run)`` when its leaf is entered and returns
``check(reading, signals) -> event name | None``, called every tick of that leaf.
"""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_detectors"]


@hookimpl
def dualtip_detectors():
    from . import guide, pickplace, push, surface

    return {
        "surface": surface.surface, "guide": guide.guide, "full_contact": guide.full_contact,
        "lift": pickplace.lift, "pulloff": pickplace.pulloff,
        "lift_limit": pickplace.lift_limit, "detached": pickplace.detached,
        "transport": pickplace.transport, "placing": pickplace.placing,
        "back": pickplace.back, "descend": pickplace.descend, "placed": pickplace.placed,
        "lost": pickplace.lost, "pushed": push.pushed,
    }
