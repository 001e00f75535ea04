"""Quantization of positions, colors and texture coordinates to the stream's
s.15 fixed point (spec 12.5, 12.6, 12.13.3, 12.13.5; compressed-geometry.md sections 6-7).

Positions are normalized by the bounding box (centre, half of the longest side)
into the open cube and rounded to `bits` bits; the returned centre and scale
are the Geom's transform (spec 12.13.3): model = stream * scale + centre.
Rounding (not Java 3D's truncation) keeps every position within half a
quantum of the source.  Normals are quantized by `hwtool.compress.normals`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import HwError


class EncodeError(HwError):
    """Geometry that cannot be encoded (bad shapes, non-finite values, bad bit counts)."""

    default_code = "HW-E-ENCODE"


def _check_bits(bits: int, low: int, high: int, what: str) -> int:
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
    lo = positions.min(axis=0)
    hi = positions.max(axis=0)
    center = (lo + hi) / 2.0
    half = float((hi - lo).max()) / 2.0
    steps = (1 << (bits - 1)) - 1
    if half <= 0.0 or steps == 0:
        return center, max(half, 1.0) if steps else max(2 * half, 1.0)
    return center, half * (1 << (bits - 1)) / steps


def quantize_positions(positions, bits: int = 16):
    """(stream int32 (N,3) in s.15 with the low 16-bits bits zero, centre, scale)."""
    bits = _check_bits(bits, 1, 16, "position bits")
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise EncodeError(f"positions must be (N, 3), got {p.shape}", code="HW-E-ENCODE-SHAPE")
    if p.shape[0] and not np.isfinite(p).all():
        raise EncodeError("positions contain NaN or infinity", code="HW-E-ENCODE-VALUE")
    if p.shape[0] == 0:
        return np.zeros((0, 3), np.int32), np.zeros(3), 1.0
    center, scale = normalization(p, bits)
    half_steps = 1 << (bits - 1)
    top = half_steps - 1
    grid = np.rint((p - center) / scale * half_steps)
    grid = np.clip(grid, -top if bits > 1 else -1, top if bits > 1 else 0)
    return (grid.astype(np.int64) << (16 - bits)).astype(np.int32), center, float(scale)


def dequantize_positions(stream, center, scale) -> np.ndarray:
    """Model coordinates of s.15 stream positions."""
    return np.asarray(stream, dtype=np.float64) / 32768.0 * scale + np.asarray(center)


def quantum(bits: int, scale: float) -> float:
    """Model-space size of one position step at `bits` bits."""
    return (1 << (16 - bits)) / 32768.0 * scale


def quantize_colors(colors, bits: int = 8):
    """Colors (N,3|4) in 0..1 to s.15 with `bits` bits of positive precision (spec 12.6).

    16 is accepted and means 15, all the fixed point has.
    A component c becomes round(c * (2^bits - 1)) << (15 - bits); 1.0 decodes as
    just under 1 (Java 3D does the same, compressed-geometry.md section 7).
    """
    bits = min(_check_bits(bits, 1, 16, "color bits"), 15)   # s.15 holds 15 bits of a positive value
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
    bits = _check_bits(bits, 1, 15, "texture coordinate bits")
    t = np.asarray(texcoords, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 2:
        raise EncodeError(f"texcoords must be (N, 2), got {t.shape}", code="HW-E-ENCODE-SHAPE")
    if t.size and not np.isfinite(t).all():
        raise EncodeError("texcoords contain NaN or infinity", code="HW-E-ENCODE-VALUE")
    unit = 1 << bits
    q = np.clip(np.rint(t * unit), -unit, unit - 1).astype(np.int64)
    return (q << (15 - bits)).astype(np.int32)


def quantize_normals(normals, bits: int = 6):
    """Nearest table entry of each normal: int64 (sextant, octant, u, v) (spec 12.7, 12.13.4).

    The same choice as `normals.encode_normals` (fold, continuous inverse of the
    parameterization, best cosine in the 4x4 grid neighbourhood, special codes
    for axes and diagonals) over `normals.normal_table()`, as one numba pass:
    the encoder's hot path, where the numpy version costs several temporaries
    per candidate.
    """
    from .normals import GRID, MAX_ANGLE, normal_table
    bits = _check_bits(bits, 0, 6, "normal bits")
    n = np.ascontiguousarray(np.asarray(normals, dtype=np.float64).reshape(-1, 3))
    table = np.ascontiguousarray(normal_table())
    return _nearest_normals(n, table, np.int64(bits), MAX_ANGLE, np.int64(GRID))


@njit(cache=True, nogil=True)
def _nearest_normals(normals, table, bits, max_angle, grid):
    count = normals.shape[0]
    sextant = np.zeros(count, np.int64)
    octant = np.zeros(count, np.int64)
    u_out = np.zeros(count, np.int64)
    v_out = np.zeros(count, np.int64)
    norms = np.sqrt((table * table).sum(axis=2))
    steps = 1 << bits
    step = grid // steps
    for k in range(count):
        x, y, z = normals[k, 0], normals[k, 1], normals[k, 2]
        o = (4 if x < 0 else 0) | (2 if y < 0 else 0) | (1 if z < 0 else 0)
        x, y, z = abs(x), abs(y), abs(z)
        s = 0
        if x < y:
            x, y = y, x
            s |= 1
        if z < y:
            y, z = z, y
            s |= 2
        if x < z:
            x, z = z, x
            s |= 4
        length = np.sqrt(x * x + y * y + z * z)
        if length > 0:
            x, y, z = x / length, y / length, z / length
        else:
            x, y, z = 1.0, 0.0, 0.0
        psi = np.arcsin(min(max(y, 0.0), 1.0))
        theta = np.arctan2(z, x)
        v_cont = psi / max_angle * steps
        u_cont = (1.0 - np.arctan(np.sin(theta)) / max_angle) * steps
        i0 = int(np.floor(u_cont))
        j0 = int(np.floor(v_cont))
        best = -np.inf
        bi = 0
        bj = 0
        for di in range(-1, 3):
            for dj in range(-1, 3):
                i = min(max(i0 + di, 0), steps)
                j = min(max(j0 + dj, 0), steps)
                if i + j > steps:
                    i = steps - j
                t = table[i * step, j * step]
                dot = (t[0] * x + t[1] * y + t[2] * z) / norms[i * step, j * step]
                if dot > best:
                    best, bi, bj = dot, i, j
        u = bi * step
        v = bj * step
        if u == grid and v == 0:            # an axis (compressed-geometry.md 8.2)
            which = 0 if (s == 0 or s == 2) else (1 if (s == 1 or s == 3) else 2)
            neg = (o & 4) if which == 0 else ((o & 2) if which == 1 else (o & 1))
            s, o = (7 if which == 2 else 6), (4 if which == 1 else 0) | (2 if neg != 0 else 0)
            u = v = 0
        elif u == 0 and v == grid:          # an octant diagonal
            s, o = 6 + ((o >> 2) & 1), 1 | (((o >> 1) & 1) << 2) | ((o & 1) << 1)
            u = v = 0
        sextant[k], octant[k], u_out[k], v_out[k] = s, o, u, v
    return sextant, octant, u_out, v_out
