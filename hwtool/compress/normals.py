"""Deering's folded normal table, both directions (spec 12.7, 12.11.5-6, 12.13.4;
compressed-geometry.md section 8).

A normal travels as (sextant, octant, u, v): the octant holds the three sign bits,
the sextant the order of |x|, |y|, |z|, and (u, v) index a regular grid of two
angles over the remaining 1/48 of the sphere (u + v <= 64 on the 6-bit grid).
Sextants 6 and 7 code the 14 special normals (6 axes + 8 octant diagonals).

Decoding follows Java 3D exactly (table entries truncated to s1.14, reverse-order
un-swap, the three wrap rules for relative normals).  Encoding picks the nearest
table entry (largest cosine) at a given bit count and substitutes special codes
for axes and diagonals, as Java 3D's compressor does.  All functions take
numpy arrays; the per-element loops are numba kernels.
"""

from __future__ import annotations

import functools

import numpy as np

from .aot import entry, njit

# asin(1/sqrt(3)): the largest inclination inside the canonical patch (Java 3D's constant).
MAX_ANGLE = 0.615479709
GRID = 64

# Wrap rules for relative normals (compressed-geometry.md 8.3), indexed by sextant 0..5.
FLIP_U = np.array([4, 5, 3, 2, 0, 1], dtype=np.int64)        # u < 0: u = -u
FLIP_UV = np.array([2, 3, 0, 1, 5, 4], dtype=np.int64)       # u + v > 64: u, v = 64 - u, 64 - v
FLIP_V_OCTANT = np.array([2, 4, 1, 1, 2, 4], dtype=np.int64)  # v < 0: v = -v, octant ^= mask

INV_SQRT3 = 1.0 / np.sqrt(3.0)


@functools.lru_cache(maxsize=1)
def normal_table() -> np.ndarray:
    """(65, 65, 3) float64 table indexed [u, v] (entries with u + v > 64 are zero).

    nx = cos(theta) cos(psi), ny = sin(psi), nz = sin(theta) cos(psi) with
    psi = MAX_ANGLE v / 64 and theta = asin(tan(MAX_ANGLE (64 - u) / 64)), each
    truncated to s1.14, evaluated in the same order as Java 3D.
    """
    u = np.arange(GRID + 1, dtype=np.float64)[:, None]
    v = np.arange(GRID + 1, dtype=np.float64)[None, :]
    psi = MAX_ANGLE * (v / 64.0)
    theta = np.arcsin(np.tan(MAX_ANGLE * ((64.0 - u) / 64.0)))
    comps = [np.cos(theta) * np.cos(psi), np.sin(psi) + 0.0 * theta, np.sin(theta) * np.cos(psi)]
    table = np.stack([np.trunc(c * 16384.0) / 16384.0 for c in comps], axis=-1)
    table[(u + v) > GRID] = 0.0
    table.setflags(write=False)
    return table


@functools.lru_cache(maxsize=1)
def unit_normal_table() -> np.ndarray:
    """`normal_table` with each entry scaled to unit length (zero entries stay zero): the
    encoder's nearest-entry search compares plain dot products."""
    table = normal_table()
    norms = np.sqrt((table * table).sum(axis=2))
    unit = np.zeros_like(table)
    used = norms > 0
    unit[used] = table[used] / norms[used][:, None]
    unit.setflags(write=False)
    return unit


# arctan on [0, 1/sqrt(2)], odd least-squares polynomial (error 1.7e-6 rad, a 5,600th of the
# 6-bit grid step): where the nearest-entry search centres its 4x4 window.
_ATAN = (0.99999196, -0.33296986, 0.1953432, -0.11756742, 0.04440431)


def _as_int(*arrays):
    return [np.asarray(a, dtype=np.int64) for a in arrays]


def decode_normals(sextant, octant, u, v) -> np.ndarray:
    """Rectilinear normals (N, 3) float64 of encoded normals (spec 12.11.6).

    u, v are on the 6-bit grid; entries outside the patch must have been
    rejected by the caller (the decoder does).  Special normals come out with
    Java 3D's signed zeros.  Runs `unfold_normal` compiled by numba.
    """
    from .decode_kernel import unfold_normals
    sextant, octant, u, v = _as_int(sextant, octant, u, v)
    shape = np.broadcast(sextant, octant, u, v).shape
    codes = np.stack([np.broadcast_to(a, shape).reshape(-1) for a in (sextant, octant, u, v)], axis=1)
    return unfold_normals(normal_table(), codes).reshape(shape + (3,))


def unfold_normal(table, sextant, octant, u, v):
    """(x, y, z) of one encoded normal: table entry, reverse un-swap, signs; or a
    special normal for sextant 6/7 (compressed-geometry.md 8.1-8.2).  Written
    for numba (the decoder kernel compiles it).  Sextant -1 is the zero vector: the
    decoder's code for "no normal decoded yet" (Java 3D starts from (0, 0, 0))."""
    if sextant < 0:
        return 0.0, 0.0, 0.0
    if sextant >= 6:
        if (octant & 1) == 0:                           # axis: 0 x, 1 y, 2/3 z
            which = ((sextant & 1) << 1) | ((octant >> 2) & 1)
            sign = -1.0 if (octant & 2) else 1.0
            return ((1.0 if which == 0 else 0.0) * sign, (1.0 if which == 1 else 0.0) * sign,
                    (1.0 if which >= 2 else 0.0) * sign)
        return (-INV_SQRT3 if sextant & 1 else INV_SQRT3, -INV_SQRT3 if octant & 4 else INV_SQRT3,
                -INV_SQRT3 if octant & 2 else INV_SQRT3)
    uc = min(max(u, 0), GRID)
    vc = min(max(v, 0), GRID)
    x = table[uc, vc, 0]
    y = table[uc, vc, 1]
    z = table[uc, vc, 2]
    if sextant & 4:
        x, z = z, x
    if sextant & 2:
        y, z = z, y
    if sextant & 1:
        x, y = y, x
    if octant & 1:
        z = -z
    if octant & 2:
        y = -y
    if octant & 4:
        x = -x
    return x, y, z


def fold(normals) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sextant, octant, folded) with folded x >= z >= y >= 0 (spec 12.13.4)."""
    n = np.array(normals, dtype=np.float64, copy=True).reshape(-1, 3)
    octant = ((n[:, 0] < 0) * 4 + (n[:, 1] < 0) * 2 + (n[:, 2] < 0) * 1).astype(np.int64)
    x, y, z = np.abs(n[:, 0]), np.abs(n[:, 1]), np.abs(n[:, 2])
    sextant = np.zeros(len(n), dtype=np.int64)
    m = x < y
    x, y = np.where(m, y, x), np.where(m, x, y)
    sextant |= m * 1
    m = z < y
    y, z = np.where(m, z, y), np.where(m, y, z)
    sextant |= m * 2
    m = x < z
    x, z = np.where(m, z, x), np.where(m, x, z)
    sextant |= m * 4
    return sextant, octant, np.stack([x, y, z], axis=-1)


def encode_normals(normals, bits: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nearest table entry of each normal at `bits` (0..6) bits per angle (spec 12.13.4).

    Returns int64 arrays (sextant, octant, u, v) with u, v on the 6-bit grid
    (multiples of 2^(6 - bits)); axes and octant diagonals come back as special
    codes (sextant 6/7, u = v = 0).  Normals need not be unit length; a zero
    normal encodes as +x.  One numba pass (the encoder's hot path): fold, the
    continuous inverse of the parameterization, then the best cosine in the 4x4
    grid neighbourhood of that point.
    """
    codes = encode_normal_rows(normals, bits)
    return codes[:, 0], codes[:, 1], codes[:, 2], codes[:, 3]


def encode_normal_rows(normals, bits: int = 6) -> np.ndarray:
    """`encode_normals` as one (N, 4) int64 array of rows (sextant, octant, u, v): the
    encoder reads a vertex's code as one cache line."""
    if not 0 <= bits <= 6:
        raise ValueError("normal bits must be 0..6")
    n = np.ascontiguousarray(np.asarray(normals, dtype=np.float64).reshape(-1, 3))
    window, winner = search_windows(bits)
    return _nearest_normals(n, window, winner, bits)


WINDOW_MARGIN = 2   # window cells beyond the grid on each side (the centre can fall just outside)


@functools.lru_cache(maxsize=7)
def search_windows(bits: int) -> tuple[np.ndarray, np.ndarray]:
    """Per window centre (i0, j0), the 16 table entries the nearest-normal search compares,
    in its order: unit vectors (cells, cells, 3, 16) and their grid points i * 65 + j
    (cells, cells, 16), cells = 2^bits + 1 + 2 * WINDOW_MARGIN.  The search then reads
    its 16 candidates from one contiguous row, without clamping each one."""
    window, winner = _fill_windows(unit_normal_table(), int(bits))
    window.setflags(write=False)
    winner.setflags(write=False)
    return window, winner


@entry
@njit(cache=True, nogil=True)
def _fill_windows(unit, bits):
    """`search_windows`' arrays, in one pass (numpy's 16 strided copies took 4.4 ms of every
    process that encodes normals): candidate k = 4 (di + 1) + (dj + 1) of centre (ci, cj) is
    grid point (ci + di, cj + dj) less the margin, clamped to the grid and folded back into
    the patch (u + v <= 2^bits)."""
    steps = 1 << bits
    step = GRID // steps
    cells = steps + 1 + 2 * WINDOW_MARGIN
    window = np.empty((cells, cells, 3, 16))
    winner = np.empty((cells, cells, 16), np.int64)
    for ci in range(cells):
        for cj in range(cells):
            k = 0
            for di in range(-1, 3):
                for dj in range(-1, 3):
                    i = min(max(ci - WINDOW_MARGIN + di, 0), steps)
                    j = min(max(cj - WINDOW_MARGIN + dj, 0), steps)
                    if i + j > steps:
                        i = steps - j
                    for c in range(3):
                        window[ci, cj, c, k] = unit[i * step, j * step, c]
                    winner[ci, cj, k] = i * (GRID + 1) + j
                    k += 1
    return window, winner


@entry
@njit(cache=True, nogil=True)
def _nearest_normals(normals, window, winner, bits):
    """`nearest_normals_into` a new array."""
    out = np.empty((normals.shape[0], 4), np.int64)
    nearest_normals_into(normals, window, winner, bits, out)
    return out


@njit(cache=True, nogil=True)
def nearest_normals_into(normals, window, winner, bits, out):
    """Rows (sextant, octant, u, v) of `encode_normal_rows` into `out` (N, 4); the windows
    from `search_windows(bits)`.

    Two loops over the normals: the fold and continuous inverse (which window), then the
    16-candidate search.  One loop doing both took 70 ns a normal, the two 47 (same codes):
    each body is short enough for the CPU to overlap the next normal's work with this one's
    long chain of divisions, square roots and compares."""
    count = normals.shape[0]
    steps = 1 << bits
    step = GRID // steps
    scale = steps / MAX_ANGLE
    a1, a3, a5, a7, a9 = _ATAN
    last_i, last_j = window.shape[0] - 1, window.shape[1] - 1
    folded = np.empty((count, 3))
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
        if x > 0:                           # x is the largest: scaled by it first, no overflow
            y, z = y / x, z / x
            length = np.sqrt(1.0 + y * y + z * z)
            x, y, z = 1.0 / length, y / length, z / length
        else:
            x, y, z = 1.0, 0.0, 0.0
        # psi = asin(y) = atan(y / h), and atan(sin(theta)) with sin(theta) = z / h, where
        # h = sqrt(x^2 + z^2) >= sqrt(2/3): both arguments lie in [0, 1/sqrt(2)]
        h = np.sqrt(x * x + z * z)
        tp = y / h
        ts = z / h
        t2 = tp * tp
        psi = tp * (a1 + t2 * (a3 + t2 * (a5 + t2 * (a7 + t2 * a9))))
        t2 = ts * ts
        at = ts * (a1 + t2 * (a3 + t2 * (a5 + t2 * (a7 + t2 * a9))))
        i0 = int(np.floor(steps - at * scale))
        j0 = int(np.floor(psi * scale))
        # the centre is within a cell of the grid for any finite normal (the clamp only
        # keeps a non-finite one inside the table)
        out[k, 0] = s
        out[k, 1] = o
        out[k, 2] = min(max(i0 + WINDOW_MARGIN, 0), last_i)
        out[k, 3] = min(max(j0 + WINDOW_MARGIN, 0), last_j)
        folded[k, 0] = x
        folded[k, 1] = y
        folded[k, 2] = z
    dots = np.empty(16)
    for k in range(count):
        ci, cj = out[k, 2], out[k, 3]
        x, y, z = folded[k, 0], folded[k, 1], folded[k, 2]
        # the first candidate of largest cosine: all 16 cosines, their maximum, then the
        # first that equals it (no compare-and-branch per candidate)
        w0 = window[ci, cj, 0]         # rows as views: no index checks inside the loop
        w1 = window[ci, cj, 1]
        w2 = window[ci, cj, 2]
        for c in range(16):
            dots[c] = w0[c] * x + w1[c] * y + w2[c] * z
        best = dots[0]
        for c in range(1, 16):
            best = max(best, dots[c])
        bk = 0
        for c in range(15, -1, -1):
            if dots[c] == best:
                bk = c
        s, o = out[k, 0], out[k, 1]
        bi = winner[ci, cj, bk] // (GRID + 1)
        bj = winner[ci, cj, bk] % (GRID + 1)
        u = bi * step
        v = bj * step
        if u == GRID and v == 0:            # an axis (compressed-geometry.md 8.2)
            which = 0 if (s == 0 or s == 2) else (1 if (s == 1 or s == 3) else 2)
            neg = (o & 4) if which == 0 else ((o & 2) if which == 1 else (o & 1))
            s, o = (7 if which == 2 else 6), (4 if which == 1 else 0) | (2 if neg != 0 else 0)
            u = v = 0
        elif u == 0 and v == GRID:          # an octant diagonal
            s, o = 6 + ((o >> 2) & 1), 1 | (((o >> 1) & 1) << 2) | ((o & 1) << 1)
            u = v = 0
        out[k, 0] = s
        out[k, 1] = o
        out[k, 2] = u
        out[k, 3] = v


def wrap_relative(sextant, octant, u, v, du, dv):
    """Decoder semantics of a relative normal (compressed-geometry.md 8.3).

    Returns (ok, sextant, octant, u, v).  ok is False when the result is not a
    table point: both wraps negative, still outside the patch after the wrap,
    or a wrap out of a special normal (the decoder's FormatError cases).
    Written for numba too: the decoder kernel compiles this very function.
    """
    u += du
    v += dv
    if u >= 0 and v >= 0 and u + v <= GRID:
        return True, sextant, octant, u, v
    if sextant >= 6:
        return False, sextant, octant, u, v
    if u < 0 and v >= 0:
        u = -u
        sextant = FLIP_U[sextant]
    elif u >= 0 and v < 0:
        v = -v
        octant = octant ^ FLIP_V_OCTANT[sextant]
    elif u >= 0 and v >= 0:
        u = GRID - u
        v = GRID - v
        sextant = FLIP_UV[sextant]
    else:
        return False, sextant, octant, u, v
    ok = u >= 0 and v >= 0 and u + v <= GRID
    return ok, sextant, octant, u, v


def apply_relative(sextant: int, octant: int, u: int, v: int, du: int, dv: int):
    """`wrap_relative` for Python callers: the new (sextant, octant, u, v) or None."""
    ok, s, o, uu, vv = wrap_relative(sextant, octant, u, v, du, dv)
    return (int(s), int(o), int(uu), int(vv)) if ok else None


def relative_deltas(prev, nxt):
    """Deltas (du, dv, ok) that take each encoded normal `prev` to `nxt` under the wrap rules.

    `prev` and `nxt` are tuples of arrays (sextant, octant, u, v).  `ok` is False
    where no delta reaches `nxt` (a special normal on either side, or sextants
    and octants the rules do not connect); du, dv are then 0.  The encoder still
    has to check that the deltas fit its token.
    """
    s1, o1, u1, v1 = _as_int(*prev)
    s2, o2, u2, v2 = _as_int(*nxt)
    return _relative_deltas(s1, o1, u1, v1, s2, o2, u2, v2)


@entry
@njit(cache=True, nogil=True)
def _relative_deltas(s1, o1, u1, v1, s2, o2, u2, v2):
    du = np.zeros(s1.shape[0], np.int64)
    dv = np.zeros(s1.shape[0], np.int64)
    ok = np.zeros(s1.shape[0], np.bool_)
    for i in range(s1.shape[0]):
        ok[i], du[i], dv[i] = relative_delta(s1[i], o1[i], u1[i], v1[i], s2[i], o2[i], u2[i], v2[i])
    return du, dv, ok


@njit(cache=True, nogil=True)
def relative_delta(s1, o1, u1, v1, s2, o2, u2, v2):
    """(ok, du, dv) taking normal 1 to normal 2: the same sextant and octant, else the
    first wrap rule (u, v, u + v; compressed-geometry.md 8.3) that reaches it."""
    if s1 >= 6 or s2 >= 6:
        return False, 0, 0
    if s1 == s2 and o1 == o2:
        return True, u2 - u1, v2 - v1
    if s2 == FLIP_U[s1] and o1 == o2 and u2 > 0:
        return True, -u2 - u1, v2 - v1
    if s1 == s2 and o2 == (o1 ^ FLIP_V_OCTANT[s1]) and v2 > 0:
        return True, u2 - u1, -v2 - v1
    if s2 == FLIP_UV[s1] and o1 == o2 and u2 + v2 < GRID:
        return True, GRID - u2 - u1, GRID - v2 - v1
    return False, 0, 0
