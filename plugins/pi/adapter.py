"""The ``pi`` device adapter: PI controllers serve the ``nanostage`` role and, when
configured, the ``motorized`` one.

Settings: rig.yaml's ``hardware.pi`` (``dualtip.supervisor.inputs.hardware.PISettings``):
one controller per stage. The vendor library is imported only here, when the controllers
are opened (extra ``dualtip[pi]``).
"""

from __future__ import annotations

from dualtip.plugins.pi.stage import PIRig, open_controller
from dualtip.supervisor.devices import DeviceAdapter, Library, device_faults, loop_clock
from dualtip.supervisor.inputs.hardware import PISettings
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.registry import PluginError, SetupRequest
from dualtip.supervisor.rig import Parts

__all__ = ["LIBRARY", "PIAdapter"]

LIBRARY = Library(
    module="pipython", package="PIPython", extra="pi", title="PI's GCS",
    driver="PI's GCS library for USB and the DLL route of TCP/IP (PI's software CD; or "
           "connect by TCP/IP with via: socket)")
STAGES = ("nanostage", "motorized")


def settings(rig: RigConfig) -> PISettings | None:
    return rig.hardware.pi if rig.hardware is not None else None


class PIAdapter(DeviceAdapter):
    """Opens each configured controller (``dualtip.plugins.pi.stage.open_controller``)."""

    name = "pi"
    library = LIBRARY

    def roles(self, rig: RigConfig) -> frozenset[str]:
        pi = settings(rig)
        if pi is None:
            return frozenset({"nanostage"})
        return frozenset(stage for stage in STAGES if getattr(pi, stage) is not None)

    def validate(self, rig: RigConfig, request: SetupRequest) -> None:
        if settings(rig) is None:
            raise PluginError("the pi adapter needs its controllers: add hardware.pi to "
                              "rig.yaml (docs/hardware.md)")

    def parts(self, rig: RigConfig, request: SetupRequest) -> Parts:
        self.validate(rig, request)
        pipython = LIBRARY.load()
        pi = settings(rig)
        links = [c.connection for c in (pi.nanostage, pi.motorized) if c is not None]
        gateway = None
        if any(link.kind == "tcpip" and link.via == "socket" for link in links):
            gateway = LIBRARY.load("pipython.pidevice.interfaces.pisocket").PISocket
        faults = device_faults(request)
        stages = {}
        try:
            for stage in STAGES:
                controller = getattr(pi, stage)
                if controller is not None:
                    stages[stage] = open_controller(
                        pipython, stage, controller, getattr(rig.stages, stage), rate=rig.rate,
                        faults=faults, socket_gateway=gateway, library=LIBRARY)
        except BaseException:
            for opened in stages.values():
                opened.close()
            raise
        pi_rig = PIRig(stages, loop_clock(request), faults)
        return Parts(roles=frozenset(stages), rig=pi_rig, realtime=True, close=pi_rig.close,
                     identity={name: stage.identity for name, stage in stages.items()})
