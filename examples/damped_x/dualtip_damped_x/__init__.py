"""An example dualtip plugin: provides the ``viscous`` feedback coupling.

Registered through its own distribution's entry point (group ``dualtip``, see this
package's ``pyproject.toml``), exactly like the built-in ``dualtip.plugins.couplings``.
"""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_couplings"]


@hookimpl
def dualtip_couplings():
    from .viscous import Viscous

    return {"viscous": Viscous}
