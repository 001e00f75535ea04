"""Quadric edge-collapse simplification of one triangle mesh (for LOD chains, spec 7.13).

The default backend is fast-simplification (Garland-Heckbert quadrics, MIT).
pymeshlab (GPL) is an optional backend behind ``pip install hwtool[meshlab]``;
it is imported only when asked for, so hwtool itself never links it.

Per-vertex attributes (normals, colors, texture coordinates) follow the
vertices that survive the collapses: every output vertex is one input vertex
moved to its quadric-optimal position, and keeps that input vertex's
attributes.  Vertices split for hard edges or texture seams stay split
(simplification runs on the mesh as given, after `weld`), so seams are
borders, and borders are preserved: no edge touching one collapses.  Without
that, quadrics erode borders (the Duck: 2.2 % of its diagonal at half the
triangles, against 0.19 % with them kept); the price is that a mesh made of
many small patches cannot get as coarse as asked, and the report says how
many triangles each level really has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UnsupportedError

BACKENDS = ("fast-simplification", "pymeshlab")
SIMPLIFY_SIZE = 100.0    # the bounding-box diagonal fast-simplification works at


@dataclass
class SimplifiedMesh:
    positions: np.ndarray        # (N, 3) float64
    triangles: np.ndarray        # (T, 3) int32
    source_vertex: np.ndarray    # (N,) int64: the input vertex each output vertex came from

    def take(self, attribute: np.ndarray | None) -> np.ndarray | None:
        """The per-vertex `attribute` of the input, carried to the output vertices."""
        return None if attribute is None else attribute[self.source_vertex]


def weld(positions: np.ndarray, triangles: np.ndarray, *attributes):
    """Merge vertices equal in position *and* every attribute; returns (positions, triangles, *attributes).

    Decoded streams repeat vertices (a vertex sent twice, poles and seams of
    parametric surfaces); unmerged, each repeat is a border the simplifier
    erodes.  Vertices that differ in any attribute (a hard edge, a texture
    seam) stay split.
    """
    columns = [np.asarray(positions, dtype=np.float64)]
    columns += [np.asarray(a, dtype=np.float64).reshape(len(positions), -1) for a in attributes if a is not None]
    key = np.ascontiguousarray(np.concatenate(columns, axis=1))
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)                      # keep the first-seen order of vertices
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keep = first[order]
    remapped = rank[inverse.reshape(-1)][np.asarray(triangles, dtype=np.int64)]
    return (columns[0][keep], remapped,
            *[None if a is None else np.asarray(a)[keep] for a in attributes])


def simplify(positions: np.ndarray, triangles: np.ndarray, fraction: float,
             backend: str = "fast-simplification") -> SimplifiedMesh:
    """Keep about `fraction` of the triangles (1.0 returns the mesh unchanged)."""
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    triangles = np.ascontiguousarray(triangles, dtype=np.int32)
    count = len(triangles)
    target = max(1, int(round(fraction * count)))
    if fraction >= 1.0 or target >= count or count < 2:
        return SimplifiedMesh(positions, triangles, np.arange(len(positions), dtype=np.int64))
    if backend == "fast-simplification":
        return _fast(positions, triangles, target)
    if backend == "pymeshlab":
        return _meshlab(positions, triangles, target)
    raise UnsupportedError(f"unknown simplification backend '{backend}'; known: {', '.join(BACKENDS)}",
                           code="HW-E-LOD-BACKEND")


def _fast(positions: np.ndarray, triangles: np.ndarray, target: int) -> SimplifiedMesh:
    import fast_simplification

    used = np.unique(triangles)
    if len(used) != len(positions):  # the core drops unreferenced vertices; keep indices honest
        remap = np.full(len(positions), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        sub = _fast(positions[used], remap[triangles].astype(np.int32), target)
        return SimplifiedMesh(sub.positions, sub.triangles, used[sub.source_vertex])
    # Its thresholds are absolute, so it works on the mesh scaled to a diagonal of
    # SIMPLIFY_SIZE (Hausdorff error at 50 / 25 / 10 % of the triangles, % of the diagonal,
    # at diagonals 0.25 / 30 / 100 / 1000: bunny 0.23, 0.31, 0.64 / 0.036, 0.091, 0.18 /
    # 0.043, 0.093, 0.21 / 0.03, 0.077, 0.17; fandisk at 30 / 100 / 1000: 0.005, 0.42, 0.89
    # / 0.004, 0.80, 0.77 / 0.43, 0.99, 6.2; rocker-arm 0.08, 0.23, 0.52 / 0.08, 0.16, 0.34
    # / 0.07, 0.27, 0.36; horse best at 100).
    lo = positions.min(axis=0)
    span = float(np.linalg.norm(positions.max(axis=0) - lo))
    unit = SIMPLIFY_SIZE / span if 0.0 < span < np.inf else 1.0
    points, faces, collapses = fast_simplification.simplify(
        (positions - lo) * unit, triangles, target_count=target, return_collapses=True, preserve_border=True)
    points = np.asarray(points, dtype=np.float64) / unit + lo
    # Survivors (never collapsed into another vertex) come out in input order.
    survivors = np.setdiff1d(np.arange(len(positions)), collapses[:, 1] if len(collapses) else [])
    if len(survivors) != len(points):
        survivors = _nearest(positions, points)
    return SimplifiedMesh(np.asarray(points, dtype=np.float64),
                          np.asarray(faces, dtype=np.int32).reshape(-1, 3), survivors)


def _meshlab(positions: np.ndarray, triangles: np.ndarray, target: int) -> SimplifiedMesh:
    try:
        import pymeshlab
    except ImportError as exc:
        raise UnsupportedError("the pymeshlab backend needs the meshlab extra (`pip install -e '.[meshlab]'`)",
                               code="HW-E-LOD-BACKEND") from exc
    meshset = pymeshlab.MeshSet()
    meshset.add_mesh(pymeshlab.Mesh(positions, triangles))
    meshset.meshing_decimation_quadric_edge_collapse(targetfacenum=target, preservenormal=True,
                                                     optimalplacement=True, autoclean=True)
    mesh = meshset.current_mesh()
    points = np.asarray(mesh.vertex_matrix(), dtype=np.float64)
    faces = np.asarray(mesh.face_matrix(), dtype=np.int32)
    return SimplifiedMesh(points, faces, _nearest(positions, points))


def _nearest(source: np.ndarray, points: np.ndarray) -> np.ndarray:
    from scipy.spatial import cKDTree

    return cKDTree(source).query(points)[1].astype(np.int64)
