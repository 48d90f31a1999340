"""The ``replay`` rig adapter: a recording's measurements fed back through the supervisor."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_rig_adapters"]


@hookimpl
def dualtip_rig_adapters():
    from dualtip.plugins.replay.adapter import make_setup

    return {"replay": make_setup}
