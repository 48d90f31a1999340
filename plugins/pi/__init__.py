"""Physik Instrumente stages as the rig adapter ``pi`` (extra ``dualtip[pi]``, serving the
``nanostage`` role and optionally ``motorized``; combine it, e.g. ``--rig pi+sim``)."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_rig_adapters"]


@hookimpl
def dualtip_rig_adapters():
    from dualtip.plugins.pi.adapter import PIAdapter

    return {"pi": PIAdapter()}
