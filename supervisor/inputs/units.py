"""Physical quantities in configuration: "0.3 um", "2.8 N/m", or plain SI numbers.

A quantity is read by a small grammar, never evaluated: a decimal number, then optionally
a unit made of at most six unit names joined by ``*``, ``/``, ``·`` or a space, each name
optionally raised to a one-digit integer or half-integer power (``m^2``, ``m**-1``,
``s^0.5``). Nothing else is
accepted, so ``1/0 um``, ``9**9**9 um`` or ``(2.5 um`` are errors, and reading takes time
linear in the text. **A number without a unit is in SI**: a YAML number (``2.5``) or a
text holding only a number (``12e-6``, which YAML 1.1 reads as a string), so
``radius: 2.5`` is 2.5 m. pint only converts each unit name to its SI factor; the result
must be a finite number. The rest of the code sees plain floats in SI (m, N, s, V).

pint's registry costs ≈ 0.4 s of CPU to build, once a process; the units the shipped
configuration and protocols write are taken from ``PINT_FACTORS`` (pint's own factors for
them, checked against pint by tests/test_units.py), so a run of those builds no registry.
"""

from __future__ import annotations

import math
import re
import sys
from functools import cache, lru_cache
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
    "Voltage",
    "parse_quantity",
]

_NUMBER = re.compile(r"\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*", re.ASCII)
_NAME = re.compile(r"([A-Za-z_µμΩ]{1,40})(?:\s*(?:\^|\*\*)\s*([+-]?\d(?:\.5)?))?(?![A-Za-z_µμΩ])")
_JOIN = re.compile(r"\s*([*/·])\s*|\s+")
_TERMS = 6
"""Most unit names in one unit (``N*s/m`` has three)."""
_SHOWN = 40
"""Longest text quoted back in a message, characters."""


def _shown(text: str) -> str:
    if len(text) <= _SHOWN:
        return repr(text)
    return f"{text[:_SHOWN]!r}… ({len(text)} characters)"


PINT_FACTORS: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "mm": 0.001, "um": 1e-06, "nm": 1e-09, "pm": 1e-12},
    "m/s": {"m/s": 1.0, "mm/s": 0.001, "um/s": 1e-06, "nm/s": 1e-09},
    "m/s^0.5": {"m/s^0.5": 1.0, "um/s^0.5": 1e-06, "nm/s^0.5": 1e-09},
    "N": {"N": 1.0, "mN": 0.001, "uN": 1e-06, "nN": 1e-09, "pN": 1e-12},
    "s": {"s": 1.0, "ms": 0.001, "us": 1e-06},
    "Hz": {"Hz": 1.0, "kHz": 1000.0},
    "N/m": {"N/m": 1.0},
    "N*s/m": {"N*s/m": 1.0},
    "J/m^2": {"J/m^2": 1.0},
    "kg": {"kg": 1.0, "g": 0.001},
    "m/V": {"m/V": 1.0, "um/V": 1e-06, "nm/V": 1e-09},
    "V": {"V": 1.0, "mV": 0.001},
    "rad": {"rad": 1.0, "deg": 0.017453292519943295},
}
"""SI unit → the unit texts written in it → pint's SI factor of that text (bit for bit)."""


@cache
def _known() -> dict[tuple[tuple[tuple[str, float], ...], str], float]:
    """``PINT_FACTORS`` by the ``_factor`` arguments each of its texts reads as."""
    return {(_unit_terms(text), unit): factor
            for unit, row in PINT_FACTORS.items() for text, factor in row.items()}


@cache
def _registry():
    """pint's registry. pint probes for scipy when imported (for wrappers dualtip never
    uses); it is hidden from that probe so that reading a quantity — ``validate``, ``--help``
    — loads no scipy, unless scipy is loaded already."""
    hidden = "scipy" not in sys.modules
    if hidden:
        sys.modules["scipy"] = None  # an import of it raises ImportError
    try:
        import pint
    finally:
        if hidden:
            del sys.modules["scipy"]
    return pint.UnitRegistry()


def _unit_terms(text: str) -> tuple[tuple[str, float], ...] | None:
    """``"N*s/m^2"`` → ``(("N", 1), ("s", 1), ("m", -2))``; None when not of the grammar."""
    terms, position, sign = [], 0, 1
    while True:
        name = _NAME.match(text, position)
        if name is None:
            return None
        power = float(name.group(2)) if name.group(2) else 1
        terms.append((name.group(1).replace("µ", "u").replace("μ", "u"), sign * power))
        position = name.end()
        if len(terms) > _TERMS:
            return None
        if position == len(text):
            return tuple(terms)
        join = _JOIN.match(text, position)
        if join is None:
            return None
        sign = -1 if join.group(1) == "/" else 1
        position = join.end()


@lru_cache(maxsize=256)
def _factor(terms: tuple[tuple[str, float], ...], unit: str) -> float:
    """SI factor of the unit ``terms`` into ``unit``; raises ``LookupError`` for an unknown
    name and ``ArithmeticError`` for a wrong dimension."""
    known = _known().get((terms, unit))
    return known if known is not None else pint_factor(terms, unit)


def pint_factor(terms: tuple[tuple[str, float], ...], unit: str) -> float:
    """``_factor`` as pint gives it (the registry built on first use)."""
    ureg = _registry()
    import pint

    quantity = ureg.Quantity(1.0)
    for name, power in terms:
        try:
            quantity = quantity * ureg.Unit(name) ** power
        except (pint.errors.PintError, AttributeError, TypeError, ValueError):
            raise LookupError(name) from None
    try:
        return float(quantity.to(ureg.Unit(unit)).magnitude)
    except (pint.errors.PintError, TypeError, ValueError):
        raise ArithmeticError(unit) from None


def _finite(value: float, text: str) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{text} is out of range (not a finite number)")
    return value


def _example(unit: str) -> str:
    return "'0.5'" if not unit else "'2.5 um'" if unit == "m" else f"'1.5 {unit}'"


def parse_quantity(value: object, unit: str, *, unit_required: bool = False) -> float:
    """Return ``value`` in the SI unit ``unit``; a number without a unit is taken as SI
    (unless ``unit_required``: a command-line option that asks for its unit).

    Raises ``ValueError`` with a readable message for anything else: a text outside the
    grammar, an unknown unit, a unit of another dimension (e.g. "3 s" where a length is
    wanted), a value that is not finite or beyond the range of a float.
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a quantity in {unit or 'no unit'}, got a boolean")
    if isinstance(value, int):
        try:
            return float(value)
        except OverflowError:
            raise ValueError(f"{_shown(str(value))} is out of range (beyond ±1.8e308)") from None
    if isinstance(value, float):
        return _finite(value, repr(value))
    if not isinstance(value, str):
        raise ValueError(f"expected a quantity in {unit or 'no unit'}, "
                         f"got {type(value).__name__}")
    number = _NUMBER.match(value)
    rest = value[number.end():] if number else value
    terms = _unit_terms(rest.rstrip()) if rest.strip() else ()
    if number is None or terms is None:
        raise ValueError(f"cannot read {_shown(value)} as a quantity in {unit or 'no unit'}: "
                         f"write a number and a unit, e.g. {_example(unit)}")
    magnitude = _finite(float(number.group(1)), _shown(value))
    if not terms and unit_required and unit:
        raise ValueError(f"{_shown(value)} is not in a unit of {unit} (give its unit)")
    if not terms:
        return magnitude
    try:
        factor = _factor(terms, unit)
    except LookupError as exc:
        raise ValueError(f"{_shown(value)}: unknown unit {exc.args[0]!r}") from None
    except ArithmeticError:
        raise ValueError(f"{_shown(value)} is not in a unit of {unit or 'no unit'}") from None
    return _finite(magnitude * factor, _shown(value))


def _unit(unit: str):
    return BeforeValidator(lambda value: parse_quantity(value, unit))


def _angle(value: object) -> float:
    """An angle must say its unit ("240 deg", "1.2 rad"): a bare number is ambiguous."""
    if not isinstance(value, str):
        raise ValueError("write an angle with its unit, e.g. 240 deg")
    number = _NUMBER.match(value)
    if number is not None and not value[number.end():].strip():
        raise ValueError(f"{_shown(value)} has no unit: write an angle with one, e.g. 240 deg")
    return parse_quantity(value, "rad")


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
Voltage = Annotated[float, _unit("V")]
Dimensionless = Annotated[float, _unit("")]
RandomWalk = Annotated[float, _unit("m/s^0.5")]
"""A random walk's amplitude, m/√s: its variance grows by its square per second."""
Angle = Annotated[float, BeforeValidator(_angle)]
"""An angle in rad, written with its unit."""
