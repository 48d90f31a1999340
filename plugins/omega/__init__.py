"""A Force Dimension haptic device (Omega class) as the rig adapter ``omega`` (extra
``dualtip[omega]``, serving the ``haptic`` role; combine it, e.g. ``--rig omega+sim``)."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_rig_adapters"]


@hookimpl
def dualtip_rig_adapters():
    from dualtip.plugins.omega.adapter import OmegaAdapter

    return {"omega": OmegaAdapter()}
