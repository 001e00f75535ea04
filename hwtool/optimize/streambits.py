"""The quantization a decoded stream lies on (spec 12.13.3-12.13.5): what re-encoding it
must not refine (LOD levels, re-quantization), read back from the values themselves.

Each field is an s.15 fixed-point value whose low bits the encoder left zero; the bits
a stream was written with are the ones no value leaves zero.
"""

from __future__ import annotations

import numpy as np


def stream_bits(decoded) -> dict[str, int]:
    """The quantization a decoded stream's fields lie on: position, normal and color bits
    (the low bits every value leaves zero; spec 12.13.3-12.13.5)."""
    bits = {"position_bits": 16 - _zero_low_bits(decoded.positions_fixed, 16)}
    if decoded.normal_codes is not None:
        bits["normal_bits"] = 6 - _zero_low_bits(decoded.normal_codes[:, 2:4], 6)
    if decoded.colors is not None and decoded.colors_fixed is not None:
        bits["color_bits"] = 15 - _zero_low_bits(decoded.colors_fixed[:, :decoded.colors.shape[1]], 15)
    return bits


def reencode_bits(own: dict[str, int], options) -> dict[str, int]:
    """The bits to re-encode a stream with: its own (`stream_bits`), or the coarser bits the
    user stated (`options.given_bits`) -- never finer than the stream, which cannot gain
    precision back, and never coarser than it unless asked."""
    return {name: min(getattr(options, name), bits) if name in options.given_bits else bits
            for name, bits in own.items()}


def _zero_low_bits(values, width: int) -> int:
    """How many low bits (at most `width`) are zero in every one of the integers."""
    ored = int(np.bitwise_or.reduce(np.asarray(values, dtype=np.int64).ravel() & ((1 << width) - 1),
                                    initial=0))
    return width if ored == 0 else (ored & -ored).bit_length() - 1


def stream_texcoord_bits(texcoords) -> int:
    """Bits per unit of the finest grid a decoded stream's texture coordinates lie on (spec 12.13.5:
    s.15 values, quantized to `bits` with the low 15 - bits zero).

    The importers choose the bits per texture (more for a texture repeated many times, where
    the stream holds the coordinates divided by the Texture's scale), so the coarser levels,
    whose vertices are level-0 vertices, are re-encoded on the same grid: every coordinate
    exactly as level 0 has it.
    """
    q = np.rint(np.asarray(texcoords, dtype=np.float64) * 32768.0).astype(np.int64).ravel()
    q = q[q != 0]
    if not len(q):
        return 1
    lowest = int((q & -q).min())      # the lowest set bit of any coordinate
    return 15 - (lowest.bit_length() - 1)
