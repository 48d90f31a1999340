"""Built-in feedback laws, one module each, registered like any third-party plugin."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_couplings"]


@hookimpl
def dualtip_couplings():
    from dualtip.plugins.couplings.amplitude_x import AmplitudeX
    from dualtip.plugins.couplings.assist_z import AssistZ
    from dualtip.plugins.couplings.feel_z import FeelZ
    from dualtip.plugins.couplings.grasp_line_y import GraspLineY
    from dualtip.plugins.couplings.null import Null
    from dualtip.plugins.couplings.push_x import PushX

    return {"null": Null, "amplitude_x": AmplitudeX, "grasp_line_y": GraspLineY,
            "assist_z": AssistZ, "feel_z": FeelZ, "push_x": PushX}
