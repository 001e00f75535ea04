"""The per-vertex fields of a stream, compiled: what each sent vertex carries (spec 12.13;
compressed-geometry.md sections 6-8).

A stream's vertex order (`encoder._topology`) fixes which vertex each command sends and
which one it is coded against; these kernels turn positions, normals and colors into the
fields of those commands -- quantized deltas with the bits they need, normal sextant /
octant / (u, v) with their relative deltas -- for one frame or a batch of frames.  The
encoder then chooses tables from the needs (`huffman`) and lays the fields out (`layout`).
"""

from __future__ import annotations

import numpy as np

from . import huffman
from .aot import entry, njit
from .normals import nearest_normals_into, relative_delta
from .quantize import bounds_of, grid_into, scale_for

_scale_for = njit(cache=True, nogil=True)(scale_for)


@entry
@njit(cache=True, nogil=True)
def frame_fields(positions, normals, grids, given_centers, given_scales, vertex, sent_at, position_bits,
                  normal_bits, window, winner, pcomp, p_need, n_fields, need_rel, need_abs):
    """Per frame f of positions (F, N, 3) and normals (F, N, 3) (or (F, 0, 3): none), in one
    call: the stream's centre and scale (`quantize.normalization`; or, when `grids` has F
    rows, the frames' `quantize_positions` already made: grids, given_centers, given_scales),
    the position deltas along the stream and the bits they need (`sent_deltas_into`) and,
    with normals, the normal fields and needs (`normal_fields_into`) of the nearest table
    normals (`normals.nearest_normals_into`; `window`, `winner` from `normals.search_windows`).
    The deltas, needs and normal fields go into the arrays given (F rows each, S or 0 columns:
    reused from batch to batch, since fresh ones cost a page fault per 4 KB, twice that on
    two threads).  The last item returned is -1, or 2 f (+ 1 for its normals) of the first
    frame with a NaN or infinity (the others are then partly unset)."""
    F, N = positions.shape[0], positions.shape[1]
    with_normals = normals.shape[1] == N and normals.shape[0] == F
    centers = np.zeros((F, 3))
    scales = np.ones(F)
    qpos = np.zeros((N, 3), np.int32)
    codes = np.empty((N if with_normals else 0, 4), np.int64)
    low = -((1 << (position_bits - 1)) - 1) if position_bits > 1 else -1
    high = (1 << (position_bits - 1)) - 1 if position_bits > 1 else 0
    bad = -1
    for f in range(F):
        p = positions[f]
        if not _finite(p):
            bad = 2 * f
            break
        if with_normals and not _finite(normals[f]):
            bad = 2 * f + 1
            break
        q = qpos
        if grids.shape[0] == F:
            q = grids[f]
            centers[f] = given_centers[f]
            scales[f] = given_scales[f]
        elif N:
            lo, hi = bounds_of(p)
            half = 0.0
            for c in range(3):
                centers[f, c] = (lo[c] + hi[c]) / 2.0
                half = max(half, hi[c] - lo[c]) if c else hi[c] - lo[c]
            scales[f] = _scale_for(half / 2.0, position_bits)
            grid_into(p, centers[f], scales[f], position_bits, low, high, qpos)
        sent_deltas_into(q, vertex, sent_at, 16 - position_bits, pcomp[f], p_need[f])
        if with_normals:
            nearest_normals_into(normals[f], window, winner, normal_bits, codes)
            normal_fields_into(codes, vertex, sent_at, 6 - normal_bits, n_fields[f], need_rel[f], need_abs[f])
    return centers, scales, pcomp, p_need, n_fields, need_rel, need_abs, bad


@njit(cache=True, nogil=True)
def _finite(a):
    """Whether every element of the (N, 3) array is finite (x - x is NaN for NaN and infinity)."""
    for i in range(a.shape[0]):
        for c in range(a.shape[1]):
            if a[i, c] - a[i, c] != 0.0:
                return False
    return True


@entry
@njit(cache=True, nogil=True)
def sent_deltas(values, vertex, sent_at, shift):
    """`sent_deltas_into` new arrays."""
    comp = np.empty((sent_at.shape[0], values.shape[1]), np.int64)
    need = np.empty(sent_at.shape[0], np.int64)
    sent_deltas_into(values, vertex, sent_at, shift, comp, need)
    return comp, need


@njit(cache=True, nogil=True)
def sent_deltas_into(values, vertex, sent_at, shift, comp, need):
    """Per sent vertex: its values (N, k) s.15 minus the previous output vertex's (zero
    before the first), 16-bit wrap, >> shift, into `comp`; and the signed bits that needs
    (>= 1) into `need`."""
    k = values.shape[1]
    for j in range(sent_at.shape[0]):
        i = sent_at[j]
        v = vertex[i]
        p = vertex[i - 1] if i > 0 else -1
        magnitude = 0          # OR of x (or ~x when negative): its bits decide the count
        nonzero = False
        for c in range(k):
            base = values[p, c] if p >= 0 else 0
            x = (((values[v, c] - base + 32768) & 0xFFFF) - 32768) >> shift
            comp[j, c] = x
            magnitude |= ~x if x < 0 else x
            nonzero |= x != 0
        need[j] = huffman.unsigned_bit_count(magnitude) + 1 if nonzero else 1


@njit(cache=True, nogil=True)
def normal_fields_into(codes, vertex, sent_at, shift, fields, need_rel, need_abs):
    """Per sent vertex: (sextant, octant, u, v, du, dv) >> shift relative to the previous
    output vertex (the zero state before the first), the bits a relative token needs
    (-1 when no wrap rule reaches it) and an absolute one needs; the writer takes (u, v)
    or (du, dv) by the token (section 8)."""
    for j in range(sent_at.shape[0]):
        i = sent_at[j]
        x = vertex[i]
        p = vertex[i - 1] if i > 0 else -1
        s, o, u, v = codes[x, 0], codes[x, 1], codes[x, 2], codes[x, 3]
        if p >= 0:
            ok, du, dv = relative_delta(codes[p, 0], codes[p, 1], codes[p, 2], codes[p, 3], s, o, u, v)
        else:
            ok, du, dv = relative_delta(0, 0, 0, 0, s, o, u, v)
        fields[j, 0] = s
        fields[j, 1] = o
        fields[j, 2] = u >> shift
        fields[j, 3] = v >> shift
        fields[j, 4] = du >> shift
        fields[j, 5] = dv >> shift
        need_rel[j] = huffman.signed_bit_count2(du >> shift, dv >> shift) if ok else -1
        need_abs[j] = huffman.unsigned_bit_count((u >> shift) | (v >> shift))
