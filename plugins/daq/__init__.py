"""NI-DAQmx photodiode inputs and piezotube outputs as the rig adapter ``daq`` (extra
``dualtip[daq]``, serving the ``photodiodes`` and ``piezotube`` roles; combine it, e.g.
``--rig daq+sim``)."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_rig_adapters"]


@hookimpl
def dualtip_rig_adapters():
    from dualtip.plugins.daq.adapter import DAQAdapter

    return {"daq": DAQAdapter()}
