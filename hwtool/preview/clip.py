"""Clipping of triangles and lines in homogeneous clip space (spec 8.7 clip distances).

Clip-space vertices are (x, y, w) with w the distance in front of the eye (the
camera looks down -Z, w = -z_eye), so the front and rear clipping planes are
``w >= near`` and ``w <= far`` exactly as in GL.  Four guard-band planes
``|x| <= g*w``, ``|y| <= g*w`` keep screen coordinates inside the rasterizer's
fixed-point range; geometry between the viewport and the guard band is left
for the rasterizer's box clamp, which is cheaper than clipping it.

Triangles crossing a plane are cut by Sutherland-Hodgman and re-fanned from
their first vertex (keeping the winding); attributes are interpolated linearly
in clip space, which is what keeps them perspective-correct afterwards.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def clip_planes(near: float, far: float, guard_x: float, guard_y: float) -> np.ndarray:
    """Planes (a, b, c, e): a*x + b*y + c*w + e >= 0 is inside."""
    return np.array([
        [0.0, 0.0, 1.0, -near],
        [0.0, 0.0, -1.0, far],
        [-1.0, 0.0, guard_x, 0.0],
        [1.0, 0.0, guard_x, 0.0],
        [0.0, -1.0, guard_y, 0.0],
        [0.0, 1.0, guard_y, 0.0],
    ])


def distances(clip: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """(M, P) signed distances of the vertices to the planes (no BLAS: see vertex.py)."""
    return np.stack([clip[:, 0] * a + clip[:, 1] * b + clip[:, 2] * c + e for a, b, c, e in planes], axis=1)


@njit(cache=True)
def _clip_polygons(clip, attr, tris, which, planes, out_clip, out_attr, out_tris, out_src, base):
    nv = 0
    nt = 0
    nplanes = planes.shape[0]
    nattr = attr.shape[1]
    cap = 3 + nplanes
    poly_c = np.empty((cap, 3))
    poly_a = np.empty((cap, nattr))
    next_c = np.empty((cap, 3))
    next_a = np.empty((cap, nattr))
    for k in range(which.shape[0]):
        t = which[k]
        n = 3
        for j in range(3):
            v = tris[t, j]
            poly_c[j, :] = clip[v, :]
            poly_a[j, :] = attr[v, :]
        for p in range(nplanes):
            m = 0
            for j in range(n):
                jn = (j + 1) % n
                dj = (planes[p, 0] * poly_c[j, 0] + planes[p, 1] * poly_c[j, 1]
                      + planes[p, 2] * poly_c[j, 2] + planes[p, 3])
                dn = (planes[p, 0] * poly_c[jn, 0] + planes[p, 1] * poly_c[jn, 1]
                      + planes[p, 2] * poly_c[jn, 2] + planes[p, 3])
                if dj >= 0:
                    next_c[m, :] = poly_c[j, :]
                    next_a[m, :] = poly_a[j, :]
                    m += 1
                if (dj >= 0) != (dn >= 0):
                    s = dj / (dj - dn)
                    next_c[m, :] = poly_c[j, :] + (poly_c[jn, :] - poly_c[j, :]) * s
                    next_a[m, :] = poly_a[j, :] + (poly_a[jn, :] - poly_a[j, :]) * s
                    m += 1
            n = m
            for j in range(n):
                poly_c[j, :] = next_c[j, :]
                poly_a[j, :] = next_a[j, :]
            if n < 3:
                break
        if n < 3:
            continue
        for j in range(n):
            out_clip[nv + j, :] = poly_c[j, :]
            out_attr[nv + j, :] = poly_a[j, :]
        for j in range(1, n - 1):
            out_tris[nt, 0] = base + nv
            out_tris[nt, 1] = base + nv + j
            out_tris[nt, 2] = base + nv + j + 1
            out_src[nt] = t
            nt += 1
        nv += n
    return nv, nt


def clip_triangles(clip: np.ndarray, attr: np.ndarray, tris: np.ndarray, planes: np.ndarray):
    """Clip triangles; returns (clip, attr, tris, source) with the cut pieces appended.

    Triangles wholly inside are kept as they are (same vertices), wholly outside one
    plane are dropped, the rest are cut; `source[i]` is the input triangle of output i.
    """
    from .vertex import classify, outcodes

    tris = np.asarray(tris, dtype=np.int32).reshape(-1, 3)
    if tris.shape[0] == 0:
        return clip, attr, tris, np.zeros(0, dtype=np.int64)
    kind = classify(tris, outcodes(clip, planes))
    cut = np.flatnonzero(kind == 1)
    if cut.size == 0:
        if not (kind == 2).any():
            return clip, attr, tris, np.arange(tris.shape[0])
        keep = np.flatnonzero(kind == 0)
        return clip, attr, tris[keep], keep
    keep = np.flatnonzero(kind == 0)
    cap_v = cut.size * (3 + planes.shape[0])
    cap_t = cut.size * (1 + planes.shape[0])
    out_clip = np.empty((cap_v, 3))
    out_attr = np.empty((cap_v, attr.shape[1]), dtype=attr.dtype)
    out_tris = np.empty((cap_t, 3), dtype=np.int32)
    out_src = np.empty(cap_t, dtype=np.int64)
    nv, nt = _clip_polygons(np.ascontiguousarray(clip, dtype=np.float64), np.ascontiguousarray(attr),
                            tris, cut, np.ascontiguousarray(planes, dtype=np.float64),
                            out_clip, out_attr, out_tris, out_src, clip.shape[0])
    return (np.concatenate([clip, out_clip[:nv]]), np.concatenate([attr, out_attr[:nv]]),
            np.concatenate([tris[keep], out_tris[:nt]]), np.concatenate([keep, out_src[:nt]]))


def clip_lines(clip: np.ndarray, attr: np.ndarray, lines: np.ndarray, planes: np.ndarray):
    """Clip segments (Liang-Barsky over the planes); returns (clip, attr, lines) with new ends appended."""
    lines = np.asarray(lines, dtype=np.int64).reshape(-1, 2)
    if lines.shape[0] == 0:
        return clip, attr, lines.astype(np.int32)
    d = distances(clip, planes)
    d0, d1 = d[lines[:, 0]], d[lines[:, 1]]  # (L, P)
    t0 = np.zeros(lines.shape[0])
    t1 = np.ones(lines.shape[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = d0 / (d0 - d1)
    entering = (d0 < 0) & (d1 >= 0)
    leaving = (d0 >= 0) & (d1 < 0)
    t0 = np.maximum(t0, np.where(entering, s, 0.0).max(axis=1))
    t1 = np.minimum(t1, np.where(leaving, s, 1.0).min(axis=1))
    visible = ~((d0 < 0) & (d1 < 0)).any(axis=1) & (t0 <= t1)
    lines, t0, t1 = lines[visible], t0[visible], t1[visible]
    a, b = lines[:, 0], lines[:, 1]
    n = clip.shape[0]

    def point(t):
        return (clip[a] + (clip[b] - clip[a]) * t[:, None],
                attr[a] + (attr[b] - attr[a]) * t[:, None].astype(attr.dtype))

    c0, a0 = point(t0)
    c1, a1 = point(t1)
    k = lines.shape[0]
    new_lines = np.stack([n + np.arange(k), n + k + np.arange(k)], axis=1).astype(np.int32)
    return (np.concatenate([clip, c0, c1]), np.concatenate([attr, a0, a1]), new_lines)


def clip_points(clip: np.ndarray, points: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """The points (vertex indices) inside every plane."""
    from .vertex import outcodes

    points = np.asarray(points, dtype=np.int64).reshape(-1)
    return points[outcodes(clip[points], planes) == 0].astype(np.int32)
