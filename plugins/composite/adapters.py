"""The adapters this plugin registers: ``rig`` (the composite) and ``terminal``."""

from __future__ import annotations

from dualtip.plugins.composite.assemble import assemble, check
from dualtip.plugins.composite.console import TerminalConsole
from dualtip.supervisor.devices import DeviceAdapter
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.registry import SetupRequest
from dualtip.supervisor.rig import Parts, Setup

__all__ = ["TerminalAdapter", "composite"]

CONSOLE = frozenset({"console"})


def composite(rig: RigConfig, request: SetupRequest) -> Setup:
    """The ``rig`` adapter: ``dualtip.plugins.composite.assemble.assemble``."""
    return assemble(rig, request)


composite.validate = check


class TerminalAdapter(DeviceAdapter):
    """Serves the ``console`` role on this process's terminal (stdin and stdout)."""

    name = "terminal"

    def roles(self, rig: RigConfig) -> frozenset[str]:
        return CONSOLE

    def parts(self, rig: RigConfig, request: SetupRequest) -> Parts:
        return Parts(roles=CONSOLE, console=TerminalConsole())
