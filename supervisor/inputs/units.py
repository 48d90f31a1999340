"""Physical quantities in configuration: "0.3 um", "2.8 N/m", or plain SI numbers.

Units are parsed once, at the edge, with pint; the rest of the code sees plain floats in
SI (m, N, s, V). A value with the wrong dimension is refused with a message saying which
unit was expected.
"""

from __future__ import annotations

from functools import cache
from typing import Annotated

from pydantic import BeforeValidator

__all__ = [
    "Angle",
    "Damping",
    "Dimensionless",
    "Force",
    "Frequency",
    "Length",
    "LengthPerVolt",
    "LengthRate",
    "Mass",
    "RandomWalk",
    "Stiffness",
    "SurfaceEnergy",
    "Time",
    "parse_quantity",
]


@cache
def _registry():
    import pint

    return pint.UnitRegistry()


def parse_quantity(value: object, unit: str) -> float:
    """Return ``value`` in the SI unit ``unit``; numbers are taken as already in SI.

    Raises ``ValueError`` with a readable message for text that is not a quantity of that
    dimension (e.g. "3 s" where a length is wanted).
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a quantity in {unit}, got a boolean")
    if isinstance(value, int | float):
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f"expected a quantity in {unit}, got {type(value).__name__}")
    import pint

    ureg = _registry()
    try:
        quantity = ureg.Quantity(value.strip().replace("µ", "u"))
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError) as exc:
        raise ValueError(f"cannot read {value!r} as a quantity in {unit}") from exc
    try:
        return float(quantity.to(unit).magnitude)
    except pint.errors.DimensionalityError:
        raise ValueError(f"{value!r} is not in a unit of {unit}") from None


def _unit(unit: str):
    return BeforeValidator(lambda value: parse_quantity(value, unit))


def _angle(value: object) -> float:
    """An angle must say its unit ("240 deg", "1.2 rad"): a bare number is ambiguous."""
    if not isinstance(value, str):
        raise ValueError("write an angle with its unit, e.g. 240 deg")
    angle = parse_quantity(value, "rad")
    if _registry().Quantity(value.strip().replace("µ", "u")).unitless:
        raise ValueError(f"{value!r} has no unit: write an angle with one, e.g. 240 deg")
    return angle


Length = Annotated[float, _unit("m")]
LengthRate = Annotated[float, _unit("m/s")]
Time = Annotated[float, _unit("s")]
Frequency = Annotated[float, _unit("Hz")]
Force = Annotated[float, _unit("N")]
Stiffness = Annotated[float, _unit("N/m")]
Damping = Annotated[float, _unit("N*s/m")]
Mass = Annotated[float, _unit("kg")]
SurfaceEnergy = Annotated[float, _unit("J/m^2")]
LengthPerVolt = Annotated[float, _unit("m/V")]
Dimensionless = Annotated[float, _unit("")]
RandomWalk = Annotated[float, _unit("m/s^0.5")]
"""A random walk's amplitude, m/√s: its variance grows by its square per second."""
Angle = Annotated[float, BeforeValidator(_angle)]
"""An angle in rad, written with its unit."""
