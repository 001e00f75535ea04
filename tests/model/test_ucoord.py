"""Universe coordinates (spec 4.1): exact parsing, printing, differences, ranges."""

from __future__ import annotations

import time
from fractions import Fraction

import pytest
from hypothesis import given, settings, strategies as st

from hwtool.model.ucoord import (AU_CM, LY_CM, ONE_CM, PARSEC_CM, PARSEC_RAW, RAW_MAX, RAW_MIN, UNITS,
                                 UniverseCoord, UniverseCoordError, exact_cm, format_length,
                                 format_length_auto, parse_length, raw_to_float, _pi_fixed)

raws = st.integers(min_value=RAW_MIN, max_value=RAW_MAX)
small_raws = st.integers(min_value=-(1 << 200), max_value=1 << 200)


def test_constants_are_the_documented_definitions():
    assert AU_CM == 149597870700 * 100
    assert LY_CM == 9460730472580800 * 100
    assert LY_CM == int(365.25 * 86400) * 299792458 * 100
    # pi to 40 digits, independently known
    pi40 = Fraction(31415926535897932384626433832795028841971, 10 ** 40)
    assert abs(Fraction(_pi_fixed(256), 1 << 256) - pi40) < Fraction(1, 10 ** 40)
    # the parsec is 648000/pi au rounded to the nearest 2**-128 cm
    exact = Fraction(648000 * AU_CM) / Fraction(_pi_fixed(700), 1 << 700)
    assert abs(PARSEC_CM - exact) <= Fraction(1, 2 * ONE_CM)
    assert PARSEC_RAW == round(exact * ONE_CM)
    assert abs(float(PARSEC_CM / 100) - 3.0856775814913673e16) <= 4  # metres (IAU 2015)


@pytest.mark.parametrize("text,cm", [
    ("1", 1), ("1 cm", 1), ("2.5 m", 250), ("-3 km", -300000), ("1e3 mm", 100), ("1 au", AU_CM),
    ("1 ly", LY_CM), ("-0.5 ly", Fraction(-LY_CM, 2)), ("1.5E2 um", Fraction(15, 1000)),
    ("+7.", 7), (".25", Fraction(1, 4)), ("0.0 ly", 0), ("  12 m  ", 1200), ("1 µm", Fraction(1, 10000)),
    ("1 kpc", PARSEC_CM * 1000),
])
def test_parse_exact(text, cm):
    assert parse_length(text) == round(Fraction(cm) * ONE_CM)


def test_parse_rounds_half_even_to_the_resolution():
    half = Fraction(1, 2 * ONE_CM)
    assert parse_length(str(_decimal(half))) == 0          # tie -> even (0)
    assert parse_length(str(_decimal(3 * half))) == 2      # tie -> even (2)
    assert parse_length("0.1") == round(Fraction(1, 10) * ONE_CM)


def _decimal(f: Fraction) -> str:
    # exact decimal of a dyadic fraction
    n, d = f.numerator, f.denominator
    k = d.bit_length() - 1
    assert d == 1 << k
    digits = n * 5 ** k
    s = str(digits).rjust(k + 1, "0")
    return f"{s[:-k]}.{s[-k:]}" if k else s


@pytest.mark.parametrize("text,code", [
    ("", "HW-E-UCOORD-SYNTAX"), ("abc", "HW-E-UCOORD-SYNTAX"), ("1..2", "HW-E-UCOORD-SYNTAX"),
    ("1 furlong", "HW-E-UCOORD-UNIT"), ("1e80 ly", "HW-E-UCOORD-RANGE"), ("2e38", "HW-E-UCOORD-RANGE"),
    ("1" * 3000, "HW-E-UCOORD-SYNTAX"), ("- 1", "HW-E-UCOORD-SYNTAX"),
])
def test_parse_errors_have_codes(text, code):
    with pytest.raises(UniverseCoordError) as info:
        parse_length(text)
    assert info.value.code == code


def test_huge_exponents_are_rejected_without_computing():
    start = time.process_time()
    with pytest.raises(UniverseCoordError):
        parse_length("1e999999999 ly")
    assert parse_length("1e-999999999 cm") == 0
    assert time.process_time() - start < 1.0


def test_range_edges():
    assert UniverseCoord(RAW_MAX, RAW_MIN, 0).raw == (RAW_MAX, RAW_MIN, 0)
    with pytest.raises(UniverseCoordError) as info:
        UniverseCoord(RAW_MAX + 1, 0, 0)
    assert info.value.code == "HW-E-UCOORD-RANGE"
    with pytest.raises(UniverseCoordError):
        UniverseCoord(0.5, 0, 0)
    with pytest.raises(UniverseCoordError):
        UniverseCoord(RAW_MAX, 0, 0) + UniverseCoord(1, 0, 0)


@settings(max_examples=300)
@given(raws, st.sampled_from(sorted(UNITS)))
def test_print_then_parse_is_exact_for_every_raw(raw, unit):
    text = format_length(raw, unit)
    assert text.endswith(" " + unit)
    assert parse_length(text) == raw


@settings(max_examples=200)
@given(st.integers(-10 ** 12, 10 ** 12), st.integers(0, 6), st.sampled_from(["cm", "m", "km", "au", "ly"]))
def test_short_decimals_print_back_as_written(mantissa, decimals, unit):
    written = str(abs(mantissa)).rjust(decimals + 1, "0")
    if decimals:
        written = f"{written[:-decimals]}.{written[-decimals:]}"
    written = "-" + written if mantissa < 0 else written
    raw = parse_length(f"{written} {unit}")
    printed = format_length(raw, unit)
    assert parse_length(printed) == raw
    # the same decimal number comes back, without trailing zeros
    assert Fraction(printed.split()[0]) == Fraction(mantissa, 10 ** decimals)
    assert len(printed) <= len(f"{written} {unit}")


def test_canonical_text_is_idempotent():
    for text in ["1.5 ly", "-2.5 m", "0.1", "12345678901234567890 km", "3 pc"]:
        raw = parse_length(text)
        once = format_length_auto(raw)
        assert format_length_auto(parse_length(once)) == once


def test_exact_cm_is_exact():
    assert exact_cm(ONE_CM) == "1 cm"
    assert exact_cm(1) == "0." + str(5 ** 128).rjust(128, "0") + " cm"
    assert Fraction(exact_cm(-12345).split()[0]) == Fraction(-12345, ONE_CM)


def test_differences_are_exact_far_from_origin():
    a = UniverseCoord.of("1000000 ly", "-3 ly", 0)
    b = UniverseCoord.of("1000000 ly", "-3 ly", "0.001 mm")
    b = UniverseCoord(b.x + 1, b.y, b.z)  # one resolution step further
    d = b - a
    assert d.raw == (1, 0, parse_length("0.001 mm"))
    dx, dy, dz = a.offset_to(b)
    assert dx == raw_to_float(1) and dz == 1e-4
    # a float64 of the absolute positions would lose all of this
    assert float(a.cm()[0]) == float(b.cm()[0])


@settings(max_examples=100)
@given(raws, raws, raws)
def test_bytes_round_trip(x, y, z):
    u = UniverseCoord(x, y, z)
    data = u.to_bytes()
    assert len(data) == 96 and UniverseCoord.from_bytes(data) == u
    assert UniverseCoord.parse(u.to_text()) == u


def test_coordinate_text():
    u = UniverseCoord.parse("1 ly, -2.5 m, 0")
    assert u.to_text() == "1 ly, -2.5 m, 0 m"
    assert u.to_text("cm") == f"{LY_CM} cm, -250 cm, 0 cm"
    with pytest.raises(UniverseCoordError):
        UniverseCoord.parse("1, 2")
    assert UniverseCoord.of(1.5, 2, Fraction(1, 4)).cm() == (Fraction(3, 2), 2, Fraction(1, 4))
    with pytest.raises(UniverseCoordError):
        UniverseCoord.of(float("nan"))
