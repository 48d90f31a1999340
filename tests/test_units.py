"""The quantity grammar (``dualtip.supervisor.inputs.units``): a number and a unit, nothing
evaluated; plain numbers are SI; every value finite; reading is linear in the text."""

import math
import time
from pathlib import Path

import pytest
from dualtip.plugins.sim.config import SimConfig
from dualtip.supervisor.inputs import units
from dualtip.supervisor.inputs.rig_config import load_model
from dualtip.supervisor.inputs.units import parse_quantity
from dualtip.supervisor.run import RunOptions, load_checked

ROOT = Path(__file__).resolve().parents[1]

HUGE = "1" + "0" * 400


@pytest.mark.parametrize(("text", "unit", "value"), [
    ("2.5 um", "m", 2.5e-6), ("2.5um", "m", 2.5e-6), ("0.5 µm", "m", 0.5e-6),
    ("2.8 N/m", "N/m", 2.8), ("2 N*s/m", "N*s/m", 2.0), ("2 N s/m", "N*s/m", 2.0),
    ("0.07 J/m^2", "J/m^2", 0.07), ("0.07 J/m**2", "J/m^2", 0.07), ("1e-6 m/V", "m/V", 1e-6),
    ("1 kHz", "Hz", 1000.0), ("-5 mm", "m", -5e-3), ("  3 N  ", "N", 3.0),
    ("5e-4", "", 5e-4), ("12e-6", "m", 12e-6), (2.5, "m", 2.5), (3, "N", 3.0),
], ids=lambda v: str(v))
def test_quantities_in_si(text, unit, value):
    assert parse_quantity(text, unit) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize(("text", "unit", "message"), [
    ("1/0 um", "m", "cannot read '1/0 um' as a quantity in m: write a number and a unit"),
    ("9**9**9 um", "m", "cannot read '9**9**9 um'"),
    ("(2.5 um", "m", "cannot read '(2.5 um'"),
    ("2.5 um)", "m", "cannot read '2.5 um)'"),
    ("2 + 3 um", "m", "cannot read"),
    ("nan", "m", "cannot read 'nan'"),
    ("inf um", "m", "cannot read 'inf um'"),
    ("__import__('os') um", "m", "cannot read"),
    ("1 m*m*m*m*m*m*m/m", "m", "cannot read"),
    ("2.5 furlongz", "m", "unknown unit 'furlongz'"),
    ("3 s", "m", "'3 s' is not in a unit of m"),
    (f"{HUGE} um", "m", "out of range"),
    ("1e400 um", "m", "out of range"),
    (int(HUGE), "m", "out of range (beyond ±1.8e308)"),
    (math.nan, "m", "out of range (not a finite number)"),
    (-math.inf, "N", "out of range (not a finite number)"),
    (True, "m", "got a boolean"),
    ([1, 2], "m", "got list"),
], ids=lambda v: str(v)[:20])
def test_anything_else_is_a_clear_error(text, unit, message):
    with pytest.raises(ValueError) as error:
        parse_quantity(text, unit)
    assert message in str(error.value)
    assert len(str(error.value)) < 200


def test_a_unit_may_be_required():
    assert parse_quantity("0.3 um", "m", unit_required=True) == pytest.approx(0.3e-6)
    with pytest.raises(ValueError, match=r"'0\.3' is not in a unit of m"):
        parse_quantity("0.3", "m", unit_required=True)


@pytest.mark.parametrize("text", [
    "1" * 1_000_000 + " um", "1 " + "m" * 1_000_000, "1 " + "m*" * 500_000 + "m",
    "1" + " " * 1_000_000 + "x", "(" * 1_000_000, "1e" + "9" * 1_000_000,
], ids=["digits", "long-name", "many-terms", "spaces", "parentheses", "exponent"])
def test_a_megabyte_of_text_is_read_in_linear_time(text):
    units._registry()  # pint's registry is built once, before timing ("1 um" does not need it)
    started = time.process_time()  # CPU, not wall: a loaded machine does not count
    with pytest.raises(ValueError):
        parse_quantity(text, "m")
    assert time.process_time() - started < 0.5  # ≈ 2 ms here; a quadratic read takes minutes


@pytest.mark.parametrize("unit", sorted(units.PINT_FACTORS))
def test_the_known_factors_are_pints_bit_for_bit(unit):
    for text, factor in units.PINT_FACTORS[unit].items():
        assert units.pint_factor(units._unit_terms(text), unit).hex() == factor.hex(), text


def test_the_shipped_configuration_and_protocols_read_without_a_unit_registry(monkeypatch):
    def no_registry():
        raise AssertionError("pint's registry was built")

    monkeypatch.setattr(units, "_registry", no_registry)
    units._factor.cache_clear()
    try:
        for protocol in ("pyramid.yaml", "pick_place.yaml"):
            load_checked(RunOptions(protocol=ROOT / "protocols" / protocol))
        load_model(SimConfig, ROOT / "config" / "sim.yaml")
        assert parse_quantity("2.5 µm", "m") == pytest.approx(2.5e-6)
        with pytest.raises(AssertionError, match="registry"):
            parse_quantity("3 furlong", "m")  # beyond the table: pint converts it
    finally:
        units._factor.cache_clear()
