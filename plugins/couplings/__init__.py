"""Built-in feedback laws, one module each, registered like any third-party plugin."""

from __future__ import annotations

from supervisor.hookspecs import hookimpl

__all__ = ["dualtip_couplings"]


@hookimpl
def dualtip_couplings():
    from .amplitude_x import AmplitudeX
    from .assist_z import AssistZ
    from .feel_z import FeelZ
    from .grasp_line_y import GraspLineY
    from .null import Null
    from .push_x import PushX

    return {"null": Null, "amplitude_x": AmplitudeX, "grasp_line_y": GraspLineY,
            "assist_z": AssistZ, "feel_z": FeelZ, "push_x": PushX}
