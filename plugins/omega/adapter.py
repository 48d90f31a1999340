"""The ``omega`` device adapter: a Force Dimension haptic device serves the ``haptic`` role.

Settings: rig.yaml's ``hardware.omega`` (``dualtip.supervisor.inputs.hardware.OmegaSettings``;
defaults without a ``hardware:`` section). The vendor library is imported only here, when
the device is opened (extra ``dualtip[omega]``).
"""

from __future__ import annotations

from dualtip.plugins.omega.handle import open_handle
from dualtip.supervisor.devices import DeviceAdapter, Library, device_faults
from dualtip.supervisor.inputs.hardware import OmegaSettings
from dualtip.supervisor.inputs.rig_config import RigConfig
from dualtip.supervisor.registry import SetupRequest
from dualtip.supervisor.rig import Parts

__all__ = ["LIBRARY", "OmegaAdapter"]

LIBRARY = Library(
    module="forcedimension_core", package="forcedimension-core", extra="omega",
    title="the Force Dimension SDK",
    driver="the Force Dimension SDK (libdrd; set FDSDK to its folder)")
HAPTIC = frozenset({"haptic"})


def settings(rig: RigConfig) -> OmegaSettings:
    """``hardware.omega``, or the defaults when rig.yaml has no ``hardware:`` section."""
    return rig.hardware.omega if rig.hardware is not None else OmegaSettings()


class OmegaAdapter(DeviceAdapter):
    """Opens the device (``dualtip.plugins.omega.handle.open_handle``) for the composite
    adapter; the run pauses while its dead-man button is released."""

    name = "omega"
    library = LIBRARY

    def roles(self, rig: RigConfig) -> frozenset[str]:
        return HAPTIC

    def parts(self, rig: RigConfig, request: SetupRequest) -> Parts:
        dhd = LIBRARY.load("forcedimension_core.dhd")
        drd = LIBRARY.load("forcedimension_core.drd")
        constants = LIBRARY.load("forcedimension_core.constants")
        handle = open_handle(dhd, drd, settings(rig), rig.haptic, dt=1.0 / rig.rate,
                             faults=device_faults(request),
                             timeout_error=int(constants.ErrorNum.TIMEOUT))
        return Parts(roles=HAPTIC, haptic=handle, realtime=True, engaged=handle.engaged,
                     close=handle.close, identity={"haptic": handle.name})
