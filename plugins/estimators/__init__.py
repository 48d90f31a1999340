"""Built-in guide estimators (`supervisor.guide`), registered like any third-party plugin."""

from __future__ import annotations

from supervisor.hookspecs import hookimpl

__all__ = ["dualtip_estimators"]


@hookimpl
def dualtip_estimators():
    from supervisor.guide import ESTIMATORS

    return dict(ESTIMATORS)
