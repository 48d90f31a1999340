"""Built-in feedback laws, one module each, registered like any third-party plugin."""

from __future__ import annotations

from supervisor.hookspecs import hookimpl

__all__ = ["dualtip_couplings"]


@hookimpl
def dualtip_couplings():
    from .assist_z import AssistZ
    from .feel_z import FeelZ
    from .null import Null

    return {"assist_z": AssistZ, "feel_z": FeelZ, "null": Null}
