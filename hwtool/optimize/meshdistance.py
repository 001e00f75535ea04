"""Geometric error between two triangle meshes: sampled symmetric Hausdorff distance.

Used to measure each LOD level against the full mesh (spec 7.13 switch
distances come from it).  Each surface is sampled (triangle centroids and
corners, and area-weighted random points from a fixed seed, so the result is
deterministic); each sample's distance to the other surface is the exact
point-to-triangle distance to candidate triangles found through a k-d tree of
seven points inside every triangle of that surface.  The result never
underestimates the distance from a sample, and is close to the true Hausdorff
distance (it can miss a maximum that falls between samples).
"""

from __future__ import annotations

import numpy as np

SAMPLES = 20_000        # random samples per surface, besides vertices and centroids
CANDIDATES = 16         # nearest candidate points whose triangles are tested exactly
SEED = 7


def surface_samples(positions: np.ndarray, triangles: np.ndarray, count: int = SAMPLES,
                    seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """Points on the surface and the triangle each lies on (deterministic).

    The triangles' centroids (at most `count` of them, spread evenly), one
    corner of as many triangles, and `count` area-weighted random points.
    """
    tri = positions[triangles]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    rng = np.random.default_rng(seed)
    total = area.sum()
    pick = (rng.choice(len(triangles), size=count, p=area / total) if total > 0
            else rng.integers(0, len(triangles), size=count))
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    t = tri[pick]
    random_points = t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])
    spread = np.unique(np.linspace(0, len(triangles) - 1, min(count, len(triangles))).astype(np.int64))
    corner = spread % 3
    points = np.concatenate([tri[spread].mean(axis=1), tri[spread, corner], random_points])
    owners = np.concatenate([spread, spread, pick])
    return points, owners


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact distances from points p[i] to triangles (a[i], b[i], c[i]) (Ericson 5.1.5)."""
    p, a, b, c = (np.ascontiguousarray(v, dtype=np.float64) for v in (p, a, b, c))
    corners = np.stack([a, b, c], axis=1)
    candidates = np.arange(len(p), dtype=np.int64).reshape(-1, 1)
    return _min_distances()(p, corners, candidates)


def _min_distances():
    from ._distance_kernel import min_point_triangle_distances
    return min_point_triangle_distances


class SurfaceDistance:
    """Distances from query points to one triangle surface."""

    def __init__(self, positions: np.ndarray, triangles: np.ndarray):
        from scipy.spatial import cKDTree

        self.positions = np.asarray(positions, dtype=np.float64)
        self.triangles = np.asarray(triangles, dtype=np.int64)
        # candidates: each triangle's centroid and points just inside it near its corners
        # and edge midpoints, so a query on or near a triangle finds that triangle
        tri = self.positions[self.triangles]
        centroid = tri.mean(axis=1)
        mids = 0.5 * (tri + np.roll(tri, -1, axis=1))
        inset = 0.8 * np.concatenate([tri, mids], axis=1) + 0.2 * centroid[:, None, :]
        points = np.concatenate([centroid, inset.reshape(-1, 3)])
        ids = np.arange(len(self.triangles))
        self.owner = np.concatenate([ids, np.repeat(ids, 6)])
        self.tree = cKDTree(points)
        self.corners = np.ascontiguousarray(self.positions[self.triangles])

    def __call__(self, query: np.ndarray, chunk: int = 50_000) -> np.ndarray:
        out = np.empty(len(query))
        kernel = _min_distances()
        query = np.ascontiguousarray(query, dtype=np.float64)
        k = min(CANDIDATES, self.tree.n)
        for start in range(0, len(query), chunk):
            q = query[start:start + chunk]
            _, nearest = self.tree.query(q, k=k, workers=-1)
            nearest = nearest.reshape(len(q), k)
            out[start:start + chunk] = kernel(q, self.corners, self.owner[nearest])
        return out


def hausdorff(a_positions, a_triangles, b_positions, b_triangles, samples: int = SAMPLES) -> float:
    """Symmetric Hausdorff distance between two surfaces (sampled; see module doc)."""
    if len(a_triangles) == 0 or len(b_triangles) == 0:
        return 0.0 if len(a_triangles) == len(b_triangles) else float("inf")
    to_b = SurfaceDistance(b_positions, b_triangles)
    to_a = SurfaceDistance(a_positions, a_triangles)
    a_points, _ = surface_samples(np.asarray(a_positions, float), np.asarray(a_triangles), samples, SEED + 1)
    b_points, _ = surface_samples(np.asarray(b_positions, float), np.asarray(b_triangles), samples, SEED + 1)
    return float(max(to_b(a_points).max(), to_a(b_points).max()))
