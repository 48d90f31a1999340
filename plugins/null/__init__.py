"""The ``null`` rig adapter: fixed readings, for timing the supervisor without a simulator."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_rig_adapters"]


@hookimpl
def dualtip_rig_adapters():
    from dualtip.plugins.null.adapter import make_setup

    return {"null": make_setup}
