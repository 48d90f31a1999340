"""The composite rig adapter ``rig`` (a ``Setup`` assembled from the adapters serving each
role: ``--rig omega+sim`` or rig.yaml's ``hardware:`` section) and the console adapter
``terminal`` (prompts printed, commands typed)."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_rig_adapters"]


@hookimpl
def dualtip_rig_adapters():
    from dualtip.plugins.composite.adapters import TerminalAdapter, composite

    return {"rig": composite, "terminal": TerminalAdapter()}
