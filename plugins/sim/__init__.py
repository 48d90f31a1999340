"""The simulated rig, registered as the rig adapter ``sim`` (the default)."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_rig_adapters"]


@hookimpl
def dualtip_rig_adapters():
    from dualtip.plugins.sim.setup import make_setup

    return {"sim": make_setup}
