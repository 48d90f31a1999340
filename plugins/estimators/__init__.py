"""Built-in guide estimators (`dualtip.supervisor.estimation.sphere_fit`), registered like any
third-party plugin."""

from __future__ import annotations

from dualtip.supervisor.hookspecs import hookimpl

__all__ = ["dualtip_estimators"]


@hookimpl
def dualtip_estimators():
    from dualtip.supervisor.estimation.sphere_fit import ESTIMATORS

    return dict(ESTIMATORS)
