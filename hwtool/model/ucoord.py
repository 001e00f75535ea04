"""Universe coordinates: three signed 256-bit fixed-point numbers, 1.0 = 1 cm (spec 4.1).

Each component is kept as a Python int, the *raw* two's-complement value with
the binary point at bit 128: the length is ``raw / 2**128`` centimetres.  The
range is ``-2**255 <= raw < 2**255`` (about +-1.8e20 light years), the
resolution 2**-128 cm (about 2.9e-39 cm).  Values never pass through a float;
differences are exact integers, converted to float64 only at the end.

Text: a component is a decimal number with an optional exponent and unit,
``"1.5 ly"``, ``"-3e4 km"``, ``"12"`` (cm by default).  Parsing is exact
rational arithmetic, rounded once to the nearest multiple of 2**-128 cm (ties
to even); it is exact whenever the value is such a multiple.  Printing gives
the shortest decimal (in the chosen unit) that parses back to the same raw
value, so text -> raw -> text is the identity on canonical text and
raw -> text -> raw is exact for every raw value.  `exact_cm` gives the exact
value (it always terminates: it is k / 2**128).

Units (exact rationals in centimetres, see `UNITS`): nm, um, mm, cm, m, km;
au = 149 597 870 700 m (IAU 2012, exact); ly = 9 460 730 472 580 800 m (Julian
year x c, exact); pc = 648000/pi au (IAU 2015) -- irrational, so hwtool
defines the parsec as that value *rounded to the nearest 2**-128 cm*
(`PARSEC_RAW`); kpc and Mpc are 10**3 and 10**6 of that parsec.
"""

from __future__ import annotations

import dataclasses
import re
from fractions import Fraction

from ..errors import ValidationError

FRAC_BITS = 128
ONE_CM = 1 << FRAC_BITS
RAW_MIN = -(1 << 255)
RAW_MAX = (1 << 255) - 1
MAX_TEXT = 2000  # characters in one component; longer text is rejected, not parsed


def _pi_fixed(bits: int) -> int:
    """floor-ish pi * 2**bits by Machin's formula in integers (error < 2**-(bits-8))."""
    guard = bits + 16
    def arctan_inv(x: int) -> int:
        one = 1 << guard
        total, term, k, x2 = 0, one // x, 1, x * x
        while term:
            total += term // k if k % 4 == 1 else -(term // k)
            term //= x2
            k += 2
        return total
    return (16 * arctan_inv(5) - 4 * arctan_inv(239)) >> 16


def _rdiv(n: int, d: int) -> int:
    """n / d (d > 0) rounded to the nearest integer, ties to even: exact integer arithmetic."""
    q, r = divmod(n, d)
    twice = 2 * r
    if twice > d or (twice == d and q % 2 == 1):
        q += 1
    return q


def _round_half_even(value: Fraction) -> int:
    return _rdiv(value.numerator, value.denominator)


AU_CM = 14959787070000                       # 149597870700 m
LY_CM = 946073047258080000                   # 9460730472580800 m
_PI = Fraction(_pi_fixed(512), 1 << 512)
PARSEC_RAW = _round_half_even(Fraction(648000 * AU_CM * ONE_CM) / _PI)
PARSEC_CM = Fraction(PARSEC_RAW, ONE_CM)

UNITS: dict[str, Fraction] = {
    "nm": Fraction(1, 10_000_000), "um": Fraction(1, 10_000), "mm": Fraction(1, 10),
    "cm": Fraction(1), "m": Fraction(100), "km": Fraction(100_000),
    "au": Fraction(AU_CM), "ly": Fraction(LY_CM),
    "pc": PARSEC_CM, "kpc": PARSEC_CM * 1000, "Mpc": PARSEC_CM * 1_000_000,
}
UNIT_ALIASES = {"µm": "um", "AU": "au", "mpc": "Mpc"}
AUTO_UNITS = ("cm", "m", "km", "au", "ly", "pc")

_NUMBER = re.compile(r"\s*([+-]?)(\d*)(?:\.(\d*))?(?:[eE]([+-]?\d+))?\s*([A-Za-zµ]*)\s*\Z")


class UniverseCoordError(ValidationError):
    """A universe coordinate that does not parse or does not fit (codes ``HW-E-UCOORD-*``)."""

    default_code = "HW-E-UCOORD"


def check_raw(raw: int, what: str = "universe coordinate") -> int:
    """`raw` if it fits in 256-bit two's complement, else a range error."""
    if not isinstance(raw, int) or isinstance(raw, bool):
        raise UniverseCoordError(f"{what} must be an int (raw 2**-128 cm units), got {type(raw).__name__}",
                                 code="HW-E-UCOORD-TYPE")
    if not RAW_MIN <= raw <= RAW_MAX:
        raise UniverseCoordError(f"{what} is out of the 256-bit range (|value| >= 2**127 cm)",
                                 code="HW-E-UCOORD-RANGE")
    return raw


def unit_cm(unit: str) -> Fraction:
    """The length of `unit` in centimetres (exact rational)."""
    key = UNIT_ALIASES.get(unit, unit)
    try:
        return UNITS[key]
    except KeyError:
        raise UniverseCoordError(f"unknown length unit {unit!r} (known: {', '.join(UNITS)})",
                                 code="HW-E-UCOORD-UNIT") from None


def parse_length(text: str, default_unit: str = "cm") -> int:
    """Raw fixed-point value of a decimal length such as ``"-1.25e3 km"`` (rounded half-even)."""
    if len(text) > MAX_TEXT:
        raise UniverseCoordError(f"length text longer than {MAX_TEXT} characters", code="HW-E-UCOORD-SYNTAX")
    m = _NUMBER.match(text)
    if not m or not (m.group(2) or m.group(3)):
        raise UniverseCoordError(f"expected a decimal length like '1.5 ly', got {text.strip()!r}",
                                 code="HW-E-UCOORD-SYNTAX")
    sign, whole, frac, exp, unit = m.groups()
    digits = (whole or "") + (frac or "")
    exponent = int(exp or 0) - len(frac or "")
    mantissa = int(digits)
    unit_value = unit_cm(unit or default_unit)
    if mantissa == 0:
        return 0
    magnitude = len(str(mantissa)) + exponent  # decimal digits above the point
    if magnitude > 80:
        raise UniverseCoordError(f"{text.strip()!r} is out of the 256-bit range", code="HW-E-UCOORD-RANGE")
    if magnitude < -80:
        return 0  # far below 2**-128 cm even in Mpc: rounds to zero
    num, den = mantissa * unit_value.numerator * ONE_CM, unit_value.denominator
    if exponent >= 0:
        num *= 10 ** exponent
    else:
        den *= 10 ** -exponent
    raw = _rdiv(num, den)
    return check_raw(-raw if sign == "-" else raw, f"{text.strip()!r}")


def _decimal(n: int, digits: int) -> str:
    """n / 10**digits as plain decimal text without trailing zeros."""
    sign = "-" if n < 0 else ""
    s = str(abs(n)).rjust(digits + 1, "0")
    whole, frac = (s[:-digits], s[-digits:]) if digits else (s, "")
    frac = frac.rstrip("0")
    return f"{sign}{whole}.{frac}" if frac else f"{sign}{whole}"


def format_length(raw: int, unit: str = "cm") -> str:
    """The shortest decimal in `unit` that parses back to exactly `raw` (unit appended).

    The decimals that parse to `raw` form an interval centred on its exact
    value, so rounding the exact value to more digits never leaves it: the
    fewest fractional digits that work are found by bisection.
    """
    check_raw(raw)
    u = unit_cm(unit)
    if raw == 0:
        return f"0 {unit}"
    # value in the unit = raw / (2**128 * u) = raw * q / (p * 2**128), u = p / q
    p, q = u.numerator, u.denominator

    def candidate(digits: int) -> int:
        return _rdiv(raw * q * 10 ** digits, p * ONE_CM)

    def works(digits: int) -> bool:
        return _rdiv(candidate(digits) * p * ONE_CM, q * 10 ** digits) == raw

    hi = max(1, len(str(p * ONE_CM // q + 1))) + 2
    while not works(hi):  # always ends: 10**-hi below the resolution
        hi *= 2
    lo = 0
    while lo < hi:
        mid = (lo + hi) // 2
        if works(mid):
            hi = mid
        else:
            lo = mid + 1
    return f"{_decimal(candidate(lo), lo)} {unit}"


def format_length_auto(raw: int, units=AUTO_UNITS) -> str:
    """`format_length` in whichever of `units` gives the shortest text (first wins ties)."""
    return min((format_length(raw, u) for u in units), key=len)


def exact_cm(raw: int) -> str:
    """The exact value in centimetres as a terminating decimal (up to 128 fractional digits)."""
    check_raw(raw)
    # raw / 2**128 == raw * 5**128 / 10**128
    return _decimal(raw * 5 ** FRAC_BITS, FRAC_BITS) + " cm"


def raw_to_float(raw: int, unit: str = "cm") -> float:
    """Correctly rounded float64 of a raw value (or raw difference) in `unit`."""
    return float(Fraction(raw, ONE_CM) / unit_cm(unit))


def _raw_from(value, default_unit: str = "cm") -> int:
    if isinstance(value, str):
        return parse_length(value, default_unit)
    if isinstance(value, bool):
        raise UniverseCoordError("a length cannot be a bool", code="HW-E-UCOORD-TYPE")
    if isinstance(value, (int, Fraction, float)):
        if isinstance(value, float) and value != value or value in (float("inf"), float("-inf")):
            raise UniverseCoordError(f"length {value!r} is not finite", code="HW-E-UCOORD-RANGE")
        return check_raw(_round_half_even(Fraction(value) * unit_cm(default_unit) * ONE_CM))
    raise UniverseCoordError(f"cannot make a length of {type(value).__name__}", code="HW-E-UCOORD-TYPE")


@dataclasses.dataclass(frozen=True)
class UniverseCoord:
    """An absolute position (HRoot, spec 6.4.1): raw x, y, z in units of 2**-128 cm."""

    x: int = 0
    y: int = 0
    z: int = 0

    def __post_init__(self):
        for axis in ("x", "y", "z"):
            check_raw(getattr(self, axis), f"universe coordinate {axis}")

    @classmethod
    def of(cls, x=0, y=0, z=0, unit: str = "cm") -> "UniverseCoord":
        """From lengths: strings with units (``"1.5 ly"``), or numbers in `unit` (exact for ints,
        Fractions and floats; a float is taken at its exact binary value)."""
        return cls(_raw_from(x, unit), _raw_from(y, unit), _raw_from(z, unit))

    @classmethod
    def parse(cls, text: str) -> "UniverseCoord":
        """From ``"x, y, z"``, each a length with an optional unit: ``"1 ly, -2.5 m, 0"``."""
        parts = text.split(",")
        if len(parts) != 3:
            raise UniverseCoordError(f"expected three comma-separated lengths, got {len(parts)}",
                                     code="HW-E-UCOORD-SYNTAX")
        return cls(*(parse_length(p) for p in parts))

    @property
    def raw(self) -> tuple[int, int, int]:
        return (self.x, self.y, self.z)

    def to_text(self, unit: str | None = None) -> str:
        """``"x, y, z"`` with each component shortest round-trip; unit None picks per component."""
        fmt = format_length_auto if unit is None else (lambda r: format_length(r, unit))
        return ", ".join(fmt(r) for r in self.raw)

    def __str__(self) -> str:
        return self.to_text()

    def cm(self) -> tuple[Fraction, Fraction, Fraction]:
        """The exact position in centimetres."""
        return tuple(Fraction(r, ONE_CM) for r in self.raw)

    def to_floats(self, unit: str = "cm") -> tuple[float, float, float]:
        """The position as correctly rounded float64 (loses precision far from 0)."""
        return tuple(raw_to_float(r, unit) for r in self.raw)

    def __add__(self, other: "UniverseCoord") -> "UniverseCoord":
        return UniverseCoord(self.x + other.x, self.y + other.y, self.z + other.z)

    def __sub__(self, other: "UniverseCoord") -> "UniverseCoord":
        """Exact difference; raises a range error when it does not fit in 256 bits."""
        return UniverseCoord(self.x - other.x, self.y - other.y, self.z - other.z)

    def offset_to(self, other: "UniverseCoord", unit: str = "cm") -> tuple[float, float, float]:
        """(other - self) computed exactly, then rounded once to float64 in `unit`.

        This is how two HRoots are placed relative to each other for rendering
        (ARCHITECTURE.md): the difference is small even when both are far out.
        """
        return tuple(raw_to_float(b - a, unit) for a, b in zip(self.raw, other.raw))

    def to_bytes(self) -> bytes:
        """96 bytes: x, y, z as 32-byte big-endian two's complement."""
        return b"".join(r.to_bytes(32, "big", signed=True) for r in self.raw)

    @classmethod
    def from_bytes(cls, data: bytes) -> "UniverseCoord":
        if len(data) != 96:
            raise UniverseCoordError(f"a universe coordinate is 96 bytes, got {len(data)}",
                                     code="HW-E-UCOORD-BYTES")
        return cls(*(int.from_bytes(data[i:i + 32], "big", signed=True) for i in (0, 32, 64)))
