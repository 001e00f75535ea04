"""Quantization of positions, colors and texture coordinates to the stream's
s.15 fixed point (spec 12.5, 12.6, 12.13.3, 12.13.5; compressed-geometry.md sections 6-7).

Positions are normalized by the bounding box (centre, half of the longest side)
into the open cube and rounded to `bits` bits; the returned centre and scale
are the Geom's transform (spec 12.13.3): model = stream * scale + centre.
Rounding (not Java 3D's truncation) keeps every position within half a
quantum of the source.  Normals are quantized by `normals.encode_normals`.
"""

from __future__ import annotations

import numpy as np

from ..errors import HwError
from .aot import entry, njit


class EncodeError(HwError):
    """Geometry that cannot be encoded (bad shapes, non-finite values, bad bit counts)."""

    default_code = "HW-E-ENCODE"


def check_bits(bits: int, low: int, high: int, what: str) -> int:
    if not isinstance(bits, (int, np.integer)) or not low <= int(bits) <= high:
        raise EncodeError(f"{what} must be an integer {low}..{high}, got {bits!r}",
                          code="HW-E-ENCODE-BITS")
    return int(bits)


def normalization(positions: np.ndarray, bits: int) -> tuple[np.ndarray, float]:
    """Centre and scale with positions = stream * scale + centre (spec 12.13.3).

    The scale is half the longest side of the bounding box, widened by
    2^(q-1) / (2^(q-1) - 1) so the extremes land on the largest q-bit value
    (compressed-geometry.md section 6).
    """
    lo, hi = _bounds(np.ascontiguousarray(positions, dtype=np.float64))
    return (lo + hi) / 2.0, scale_for(float((hi - lo).max()) / 2.0, bits)


def scale_for(half: float, bits: int) -> float:
    """The stream scale for a bounding box of half-side `half` (`normalization`); written for
    numba too (`fields.frame_fields` compiles this very function)."""
    steps = (1 << (bits - 1)) - 1
    if half <= 0.0 or steps == 0:
        return max(half, 1.0) if steps else max(2 * half, 1.0)
    return half * (1 << (bits - 1)) / steps


def grid_limits(bits: int) -> tuple[int, int]:
    """The clamp of `bits`-bit grid values: (-(2^(bits-1) - 1), 2^(bits-1) - 1), (-1, 0) at 1 bit."""
    top = (1 << (bits - 1)) - 1
    return (-top, top) if bits > 1 else (-1, 0)


def quantize_positions(positions, bits: int = 16, center_scale: tuple | None = None):
    """(stream int32 (N,3) in s.15 with the low 16-bits bits zero, centre, scale); the centre
    and scale given in `center_scale` instead of the bounding box's (a stream re-quantized in
    its own coordinates), with what falls outside the cube clamped to it."""
    bits = check_bits(bits, 1, 16, "position bits")
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise EncodeError(f"positions must be (N, 3), got {p.shape}", code="HW-E-ENCODE-SHAPE")
    if p.shape[0] and not np.isfinite(p).all():
        raise EncodeError("positions contain NaN or infinity", code="HW-E-ENCODE-VALUE")
    if p.shape[0] == 0:
        return np.zeros((0, 3), np.int32), np.zeros(3), 1.0
    p = np.ascontiguousarray(p)
    if center_scale is None:
        center, scale = normalization(p, bits)
    else:
        center, scale = np.asarray(center_scale[0], dtype=np.float64), float(center_scale[1])
    low, high = grid_limits(bits)
    grid = _grid(p, center, float(scale), np.int64(bits), np.int64(low), np.int64(high))
    return grid, center, float(scale)


@entry
@njit(cache=True, nogil=True)
def _bounds(p):
    """`bounds_of` for Python callers."""
    return bounds_of(p)


@njit(cache=True, nogil=True)
def bounds_of(p):
    """Per-axis minimum and maximum (numpy's axis-0 reductions of an (N, 3) array are
    ~30x slower)."""
    lo = p[0].copy()
    hi = p[0].copy()
    for i in range(1, p.shape[0]):
        for c in range(p.shape[1]):
            x = p[i, c]
            if x < lo[c]:
                lo[c] = x
            if x > hi[c]:
                hi[c] = x
    return lo, hi


@entry
@njit(cache=True, nogil=True)
def _grid(p, center, scale, bits, low, high):
    """`grid_into` a new array."""
    out = np.empty(p.shape, np.int32)
    grid_into(p, center, scale, bits, low, high, out)
    return out


@njit(cache=True, nogil=True)
def grid_into(p, center, scale, bits, low, high, out):
    """round((p - center) / scale * 2^(bits-1)), clamped to [low, high], as s.15, into `out`."""
    half_steps = 1 << (bits - 1)
    for i in range(p.shape[0]):
        for c in range(p.shape[1]):
            g = np.rint((p[i, c] - center[c]) / scale * half_steps)
            g = min(max(g, low), high)
            out[i, c] = np.int32(np.int64(g) << (16 - bits))


def quantum(bits: int, scale: float) -> float:
    """Model-space size of one position step at `bits` bits."""
    return (1 << (16 - bits)) / 32768.0 * scale


def quantize_colors(colors, bits: int = 8):
    """Colors (N,3|4) in 0..1 to s.15 with `bits` bits of positive precision (spec 12.6).

    16 is accepted and means 15, all the fixed point has.
    A component c becomes round(c * (2^bits - 1)) << (15 - bits); 1.0 decodes as
    just under 1 (Java 3D does the same, compressed-geometry.md section 7).
    """
    bits = min(check_bits(bits, 1, 16, "color bits"), 15)   # s.15 holds 15 bits of a positive value
    c = np.asarray(colors, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] not in (3, 4):
        raise EncodeError(f"colors must be (N, 3) or (N, 4), got {c.shape}", code="HW-E-ENCODE-SHAPE")
    if c.size and not np.isfinite(c).all():
        raise EncodeError("colors contain NaN or infinity", code="HW-E-ENCODE-VALUE")
    levels = (1 << bits) - 1
    q = np.rint(np.clip(c, 0.0, 1.0) * levels).astype(np.int64)
    return (q << (15 - bits)).astype(np.int32)


def quantize_texcoords(texcoords, bits: int = 12):
    """Texture coordinates (N,2) to s.15 in the color slot (tex mode, spec 12.13.5).

    The slot holds values in [-1, 1); coordinates outside are clamped (the
    caller warns).  `bits` counts the bits per unit, sign excluded.
    """
    bits = check_bits(bits, 1, 15, "texture coordinate bits")
    t = np.asarray(texcoords, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 2:
        raise EncodeError(f"texcoords must be (N, 2), got {t.shape}", code="HW-E-ENCODE-SHAPE")
    if t.size and not np.isfinite(t).all():
        raise EncodeError("texcoords contain NaN or infinity", code="HW-E-ENCODE-VALUE")
    unit = 1 << bits
    q = np.clip(np.rint(t * unit), -unit, unit - 1).astype(np.int64)
    return (q << (15 - bits)).astype(np.int32)
