"""numba kernel: distance from each point to the nearest of its candidate triangles.

The closest point on a triangle by Voronoi regions (Ericson, Real-Time
Collision Detection, 5.1.5); a zero-area triangle (LOD levels and decoded
streams keep them) is measured as its three edges.  Separate module so numba loads only when a
distance is measured.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _segment_distance(px, py, pz, ax, ay, az, bx, by, bz):
    """Distance from p to the segment ab (a point when a == b)."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    length2 = ux * ux + uy * uy + uz * uz
    s = 0.0
    if length2 > 0.0:
        s = min(max(((px - ax) * ux + (py - ay) * uy + (pz - az) * uz) / length2, 0.0), 1.0)
    dx, dy, dz = px - (ax + s * ux), py - (ay + s * uy), pz - (az + s * uz)
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _degenerate_distance(px, py, pz, t):
    """A zero-area triangle is the union of its edges: the nearest of the three segments."""
    d = _segment_distance(px, py, pz, t[0, 0], t[0, 1], t[0, 2], t[1, 0], t[1, 1], t[1, 2])
    d = min(d, _segment_distance(px, py, pz, t[1, 0], t[1, 1], t[1, 2], t[2, 0], t[2, 1], t[2, 2]))
    return min(d, _segment_distance(px, py, pz, t[2, 0], t[2, 1], t[2, 2], t[0, 0], t[0, 1], t[0, 2]))


@njit(cache=True)
def _distance(px, py, pz, t):
    ax, ay, az = t[0, 0], t[0, 1], t[0, 2]
    abx, aby, abz = t[1, 0] - ax, t[1, 1] - ay, t[1, 2] - az
    acx, acy, acz = t[2, 0] - ax, t[2, 1] - ay, t[2, 2] - az
    # zero-area triangles (coincident or collinear corners) would divide by zero in the
    # regions below (d1 - d3 = |ab|^2, ..., va + vb + vc = |ab x ac|^2): they, and needles
    # thinner than 1e-6 rad (off their edges by less than 1e-6 of their size), are their edges
    nx, ny, nz = aby * acz - abz * acy, abz * acx - abx * acz, abx * acy - aby * acx
    ab2 = abx * abx + aby * aby + abz * abz
    ac2 = acx * acx + acy * acy + acz * acz
    if nx * nx + ny * ny + nz * nz <= 1e-12 * ab2 * ac2:
        return _degenerate_distance(px, py, pz, t)
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = ax, ay, az
    else:
        bpx, bpy, bpz = px - t[1, 0], py - t[1, 1], pz - t[1, 2]
        d3 = abx * bpx + aby * bpy + abz * bpz
        d4 = acx * bpx + acy * bpy + acz * bpz
        cpx, cpy, cpz = px - t[2, 0], py - t[2, 1], pz - t[2, 2]
        d5 = abx * cpx + aby * cpy + abz * cpz
        d6 = acx * cpx + acy * cpy + acz * cpz
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            qx, qy, qz = t[1, 0], t[1, 1], t[1, 2]
        elif d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = t[2, 0], t[2, 1], t[2, 2]
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            v = d1 / (d1 - d3)
            qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            w = d2 / (d2 - d6)
            qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx = t[1, 0] + w * (t[2, 0] - t[1, 0])
            qy = t[1, 1] + w * (t[2, 1] - t[1, 1])
            qz = t[1, 2] + w * (t[2, 2] - t[1, 2])
        else:  # inside: denom = |ab x ac|^2 (rounding aside)
            denom = va + vb + vc
            if denom <= 0.0:
                return _degenerate_distance(px, py, pz, t)
            v = vb / denom
            w = vc / denom
            qx = ax + abx * v + acx * w
            qy = ay + aby * v + acy * w
            qz = az + abz * v + acz * w
    dx, dy, dz = px - qx, py - qy, pz - qz
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def min_point_triangle_distances(points, corners, candidates):
    """points (N,3); corners (T,3,3); candidates (N,K) triangle ids -> (N,) minimum distances."""
    n, k = candidates.shape
    out = np.empty(n)
    for i in range(n):
        best = np.inf
        for j in range(k):
            d = _distance(points[i, 0], points[i, 1], points[i, 2], corners[candidates[i, j]])
            if d < best:
                best = d
        out[i] = best
    return out
