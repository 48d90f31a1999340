"""An example dualtip plugin: the ``viscous`` feedback coupling and the ``auto_release``
detector.

Registered through its own distribution's entry point (group ``dualtip``, see this
package's ``pyproject.toml``), exactly like the built-in ``dualtip.plugins.couplings`` and
``dualtip.plugins.detectors``.
"""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_couplings", "dualtip_detectors"]


@hookimpl
def dualtip_couplings():
    from .viscous import Viscous

    return {"viscous": Viscous}


@hookimpl
def dualtip_detectors():
    from .release import auto_release

    return {"auto_release": auto_release}
