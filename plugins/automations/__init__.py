"""Built-in automations (motions the supervisor performs itself), registered like any plugin.

An automation factory is called as ``factory(spec, run, reading)`` when its leaf is entered
and returns ``automation(reading, signals, command, dt) -> event name | None``, called every
tick of that leaf; it writes its actuator's set-point into ``command``.
"""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_automations"]


@hookimpl
def dualtip_automations():
    from .calibrate import Calibrate
    from .centring import Centre, Level
    from .grip import RecordGrip
    from .height import Lower, Retract
    from .push import BackOff
    from .release import Part
    from .stop import VerticalStop
    from .survey import Survey

    return {"centre": Centre, "level": Level, "lower": Lower, "retract": Retract,
            "calibrate": Calibrate,
            "record_grip": RecordGrip, "part": Part, "back_off": BackOff,
            "vertical_stop": VerticalStop, "survey": Survey}
