"""Exact text forms of component values (docs/hwt-format.md, "Values").

Floats are written in the shortest form that reads back to the same value:
double-precision components as Python's ``repr``, single-precision ones as
the shortest decimal that rounds to the same float32 (so ``0.1`` stays
``0.1`` instead of ``0.10000000149011612``).  Strings are quoted with a small
set of escapes; everything printable, including all of Unicode, is written
as itself.
"""

from __future__ import annotations

import math

from ..errors import HwError, ValidationError
from ..model.f32 import f32

_F32_CACHE: dict[float, str] = {}


def format_f64(x: float) -> str:
    if x != x:
        raise ValidationError("NaN cannot be written (not a valid component value)",
                              code="HW-E-HWT-NAN")
    return repr(float(x))


def format_f32(x: float) -> str:
    """The shortest decimal whose float32 rounding is the float32 rounding of `x`."""
    if x == 0.0:
        return repr(float(x))  # before the cache: 0.0 and -0.0 are equal keys
    text = _F32_CACHE.get(x)
    if text is not None:
        return text
    if x != x:
        raise ValidationError("NaN cannot be written (not a valid component value)",
                              code="HW-E-HWT-NAN")
    v = f32(x)
    if math.isinf(v) or v == 0.0:  # v is 0.0 when x underflows
        text = repr(v)
    else:
        for digits in range(1, 10):
            candidate = float(f"{v:.{digits}g}")
            if f32(candidate) == v:
                text = repr(candidate)
                break
        else:  # unreachable: 9 significant digits always round-trip a float32
            text = repr(v)
    if len(_F32_CACHE) < 65536:
        _F32_CACHE[x] = text
    return text


_QUOTE = {'"': '\\"', "\\": "\\\\", "\n": "\\n", "\t": "\\t", "\r": "\\r", "\0": "\\0"}


def quote(text: str) -> str:
    """A double-quoted string literal that the lexer reads back as `text`."""
    out = ['"']
    for ch in text:
        rep = _QUOTE.get(ch)
        if rep is not None:
            out.append(rep)
        elif ch.isprintable() and not 0xD800 <= ord(ch) <= 0xDFFF:
            out.append(ch)
        elif ord(ch) <= 0xFF:
            out.append(f"\\x{ord(ch):02x}")
        elif ord(ch) <= 0xFFFF:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(f"\\U{ord(ch):08x}")
    out.append('"')
    return "".join(out)


def hex_lines(data: bytes, width: int = 32) -> list[str]:
    """`data` as lines of lower-case hex, `width` bytes per line, 4-byte groups."""
    lines = []
    for start in range(0, len(data), width):
        chunk = data[start:start + width].hex()
        lines.append(" ".join(chunk[i:i + 8] for i in range(0, len(chunk), 8)))
    return lines


def enum_name(member) -> str:
    return member.name.lower()


def flags_text(value: int, enum_cls, lower: bool = False) -> str:
    """``A | B`` from the members of an IntFlag, unknown bits as one hex number; 0 is NONE."""
    value = int(value)
    names = []
    rest = value
    for member in enum_cls:
        bit = int(member)
        if bit and bit & (bit - 1) == 0 and value & bit:
            names.append(member.name.lower() if lower else member.name)
            rest &= ~bit
    if rest:
        names.append(f"0x{rest:x}")
    if not names:
        return "none" if lower else "NONE"
    return " | ".join(names)


def ucoord_text(coord) -> str:
    """Each axis as the model's shortest exact length with a unit (spec 4.1)."""
    from ..model.ucoord import exact_cm, format_length_auto
    parts = []
    for raw in coord.raw:
        try:
            parts.append(format_length_auto(raw))
        except HwError:  # the shortest text rounds out of range at the very edge: be exact
            parts.append(exact_cm(raw))
    return ", ".join(parts)
