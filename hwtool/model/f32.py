"""Rounding to IEEE single precision, the storage of every F32 component.

Components the spec types as single precision (quaternions, colors, opacity,
Colorer/Opacator/RPath values, ...) are kept as Python floats that are exactly
representable as float32, so that writing them as 4 bytes and reading them
back gives the same value (and the same ``.hwt`` text).  The rounding happens
once, when a node or a `GenOri` is constructed (``__post_init__``); see
docs/object-model.md, "Single precision".
"""

from __future__ import annotations

import math
import struct

_F32 = struct.Struct(">f")


def f32(x: float) -> float:
    """`x` rounded to the nearest float32 (ties to even), as a Python float.

    Finite values beyond the float32 range become +-inf, as IEEE rounding says;
    NaN stays NaN.  Validation reports non-finite values where they matter.
    """
    x = float(x)
    try:
        return _F32.unpack(_F32.pack(x))[0]
    except OverflowError:  # |x| rounds past float32 max
        return math.copysign(math.inf, x)


_F32_TUPLES = {n: struct.Struct(f">{n}f") for n in (3, 4)}


def f32_tuple(values, n: int) -> tuple[float, ...]:
    """`n` values rounded to float32, as a tuple (used for colors, quaternions, ...)."""
    packer = _F32_TUPLES.get(n)
    if packer is not None and type(values) is tuple and len(values) == n:
        try:
            return packer.unpack(packer.pack(*values))
        except (struct.error, OverflowError):
            pass  # non-numbers or beyond float32: the general path says which
    out = tuple(f32(v) for v in values)
    if len(out) != n:
        raise ValueError(f"expected {n} values, got {len(out)}")
    return out
