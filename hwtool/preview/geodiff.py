"""How far two scenes' surfaces are apart (the geometric half of `hwtool diff`).

Both scenes are evaluated at time 0 without a viewer (finest LOD levels,
immediate links, transforms applied, `evaluate.py`), and their triangles
pooled.  Each surface is sampled (`optimize.meshdistance.surface_samples`:
centroids, corners and area-weighted points, fixed seeds) and every sample's
nearest point on the *other* surface is found exactly among candidate faces
(`nearest_on_surface`).  From these:

- symmetric Hausdorff distance (max of the two directed maxima) and mean
  surface distance (mean of the two directed means), both also divided by
  the bounding-box diagonal of A; distances under `TOLERANCE` of the diagonal
  are floating-point rounding and count as 0;
- normal angle error: the angle between a sample's face normal and the normal
  of the nearest face on the other side (of the faces within `NORMAL_TIE` of the
  nearest, the best aligned), in degrees (mean, 95th percentile, max),
  orientation included (a flipped face counts 180);
- vertex and triangle counts, names present on one side only, and the
  animation length (latest end of any one-shot / cycle of any elemental
  operator, spec 7.1.3).
"""

from __future__ import annotations

import numpy as np

from ..model import LOD, ElementalOperator, Scene
from ..model.walk import iter_nodes
from ..optimize.meshdistance import surface_samples
from .frame import Frame

SAMPLES = 20000
CANDIDATES = 12
SEED = 20261213
TOLERANCE = 1e-9  # of the diagonal: closer than this is the same point (float rounding)
# Of the diagonal: faces this little farther than the nearest one count as nearest when a
# sample's normal is compared (a sample on an edge or corner is as near to every face there,
# up to the other side's rounding: against a float32 export of the same bunny, 1e-9 picked a
# neighbour face by its rounding, and the corners read 1.2 degrees mean, 91 max).
NORMAL_TIE = 1e-5
ALIGNED = 0.999  # cosine: a nearest face turned further from the sample's is searched again


def surface(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (N, 3), triangles (T, 3)) of every mesh of the frame, pooled."""
    verts, tris, base = [], [], 0
    for mesh in frame.meshes:
        t = np.asarray(mesh.triangles, dtype=np.int64).reshape(-1, 3)
        verts.append(np.asarray(mesh.positions, dtype=np.float64))
        tris.append(t + base)
        base += len(mesh.positions)
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(verts), np.concatenate(tris)


def _with_area(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    _, area = _face_normals(vertices[triangles])
    return triangles[area > 0]


def _face_normals(tri_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cross = np.cross(tri_xyz[:, 1] - tri_xyz[:, 0], tri_xyz[:, 2] - tri_xyz[:, 0])
    area = np.linalg.norm(cross, axis=1)
    return cross / np.where(area > 0, area, 1.0)[:, None], area / 2.0


def _exact(points, corners, cand, normals=None, face_normals=None, tie=0.0):
    """(distance, face) of the closest candidate: cand is (n, k) face indices per point.

    Exact point-triangle distances (the optimize area's kernel, one candidate
    column at a time).  With `normals` (the points' own face normals), among
    candidates within `tie` of the closest the best-aligned face wins (a
    point on an edge, or on back-to-back faces, is as near to both; its own
    side's face is the one to compare with); the distance is the closest's.
    """
    from ..optimize._distance_kernel import min_point_triangle_distances

    points = np.ascontiguousarray(points, dtype=np.float64)
    cand = np.ascontiguousarray(cand, dtype=np.int64)
    dist = np.stack([min_point_triangle_distances(points, corners, np.ascontiguousarray(cand[:, j:j + 1]))
                     for j in range(cand.shape[1])], axis=1)
    rows = np.arange(len(points))
    if normals is None:
        best = dist.argmin(axis=1)
    else:
        tied = dist <= dist.min(axis=1, keepdims=True) + tie
        align = np.einsum("nkj,nj->nk", face_normals[cand], normals)
        best = np.where(tied, align, -np.inf).argmax(axis=1)
        return dist.min(axis=1), cand[rows, best]
    return dist[rows, best], cand[rows, best]


def nearest_on_surface(points, vertices, triangles, samples, tolerance=0.0, normals=None, tie=None):
    """(distance, nearest face) from each point to the triangle surface, exactly.

    First guess: the owners of the `CANDIDATES` nearest of the surface's own
    `samples` (points, owner faces; dense and area-weighted) and the nearest face
    centroids, measured exactly (`_exact`).  Then every
    face that could still be closer -- its centroid within the guess plus its
    bounding radius; faces are binned by radius so each bin is one ball query --
    is measured too, for the points farther than `tolerance` and, with `normals`,
    for those whose match is turned more than `ALIGNED` from their own face (at
    edges, or the other side of a double-sided sheet): as near (within `tie`, default
    `tolerance`), the better-aligned face wins (see `_exact`); the distance is always
    the nearest face's.
    """
    tie = tolerance if tie is None else tie
    from scipy.spatial import cKDTree

    tri_xyz = np.ascontiguousarray(vertices[triangles], dtype=np.float64)
    face_normals, _ = _face_normals(tri_xyz)
    centroids = tri_xyz.mean(axis=1)
    radius = np.linalg.norm(tri_xyz - centroids[:, None, :], axis=2).max(axis=1)
    sample_points, owners = samples
    k1 = min(CANDIDATES, len(sample_points))
    k2 = min(CANDIDATES // 2, len(triangles))
    _, near_samples = cKDTree(sample_points).query(points, k=k1)
    _, near_centroids = cKDTree(centroids).query(points, k=k2)
    cand = np.concatenate([owners[near_samples.reshape(len(points), k1)],
                           near_centroids.reshape(len(points), k2)], axis=1)
    distance, face = _exact(points, tri_xyz, cand, normals, face_normals, tie)
    align = np.einsum("ij,ij->i", face_normals[face], normals) if normals is not None else None
    # refine the points that may be off, and those matched to a face turned from theirs (an edge,
    # the other side of a double-sided sheet)
    todo = np.flatnonzero((distance > tolerance) | ((align < ALIGNED) if align is not None else False))
    if todo.size == 0:
        return distance, face
    matched = distance.copy()   # the distance to the face chosen so far
    bins = np.floor(np.log2(np.maximum(radius, 1e-300))).astype(np.int64)
    for b in np.unique(bins):
        members = np.flatnonzero(bins == b)
        reach = float(radius[members].max())
        hits = cKDTree(centroids[members]).query_ball_point(points[todo], distance[todo] + tolerance + reach)
        counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
        if counts.sum() == 0:
            continue
        owner_point = np.repeat(todo, counts)
        faces = members[np.concatenate([np.asarray(h, dtype=np.int64) for h in hits if h])]
        d, _ = _exact(points[owner_point], tri_xyz, faces[:, None])
        np.minimum.at(distance, owner_point, d)          # the surface's distance, whichever face
        # nearer by more than the tie wins; as near, the better-aligned face wins
        near = np.round(d / tie) if tie > 0 else d
        a = np.einsum("ij,ij->i", face_normals[faces], normals[owner_point]) if align is not None \
            else np.zeros(len(d))
        order = np.lexsort((-a, near, owner_point))
        first = np.ones(len(order), dtype=bool)
        first[1:] = owner_point[order][1:] != owner_point[order][:-1]
        pick = order[first]
        who = owner_point[pick]
        better = d[pick] < matched[who] - tie
        if align is not None:
            better |= (d[pick] <= distance[who] + tie) & (a[pick] > align[who])
            align[who[better]] = a[pick][better]
        matched[who[better]] = d[pick][better]
        face[who[better]] = faces[pick][better]
    return distance, face


def animation_length(scene: Scene) -> float:
    """Latest time any elemental operator finishes a one-shot or its first cycle (0 if none)."""
    end = 0.0
    for node in iter_nodes(scene.roots):
        if not isinstance(node, ElementalOperator) or isinstance(node, LOD):
            continue
        w = node.waveform
        f, b = max(node.forward_time, 0.0), max(node.backward_time, 0.0)
        wf, wb = max(node.forward_wait, 0.0), max(node.backward_wait, 0.0)
        span = (f if w.forward else 0.0) + (b if w.backward else 0.0)
        if w.forward and w.backward:
            span += wf + (wb if w.looping else 0.0)
        elif w.looping:
            span += wf if w.forward else wb
        end = max(end, node.time_zero + node.phase + span)
    return end


def _names(scene: Scene) -> set[str]:
    return {n.name for n in iter_nodes(scene.roots) if getattr(n, "name", "")}


def compare(frame_a: Frame, frame_b: Frame, scene_a: Scene, scene_b: Scene) -> dict:
    """The geometric difference report (keys documented in docs/preview.md)."""
    va, ta = surface(frame_a)
    vb, tb = surface(frame_b)
    out = {"a": {"vertices": int(len(va)), "triangles": int(len(ta))},
           "b": {"vertices": int(len(vb)), "triangles": int(len(tb))}}
    names_a, names_b = _names(scene_a), _names(scene_b)
    out["names_only_in_a"] = sorted(names_a - names_b)
    out["names_only_in_b"] = sorted(names_b - names_a)
    out["animation_length_s"] = {"a": animation_length(scene_a), "b": animation_length(scene_b)}
    ta, tb = _with_area(va, ta), _with_area(vb, tb)  # zero-area faces add no surface
    if len(ta) == 0 or len(tb) == 0:
        out["surface"] = None
        return out
    lo = va.min(axis=0)
    diagonal = float(np.linalg.norm(va.max(axis=0) - lo)) or 1.0
    samples_a = surface_samples(va, ta, SAMPLES, SEED)
    samples_b = surface_samples(vb, tb, SAMPLES, SEED + 1)
    tolerance = diagonal * TOLERANCE
    tie = diagonal * NORMAL_TIE
    normals_a, _ = _face_normals(va[ta])
    normals_b, _ = _face_normals(vb[tb])
    d_ab, f_ab = nearest_on_surface(samples_a[0], vb, tb, samples_b, tolerance, normals_a[samples_a[1]], tie)
    d_ba, f_ba = nearest_on_surface(samples_b[0], va, ta, samples_a, tolerance, normals_b[samples_b[1]], tie)
    d_ab = np.where(d_ab <= tolerance, 0.0, d_ab)  # rounding of the closest-point arithmetic
    d_ba = np.where(d_ba <= tolerance, 0.0, d_ba)
    cos_ab = np.einsum("ij,ij->i", normals_a[samples_a[1]], normals_b[f_ab])
    cos_ba = np.einsum("ij,ij->i", normals_b[samples_b[1]], normals_a[f_ba])
    angles = np.degrees(np.arccos(np.clip(np.concatenate([cos_ab, cos_ba]), -1.0, 1.0)))
    hausdorff = float(max(d_ab.max(), d_ba.max()))
    mean = float((d_ab.mean() + d_ba.mean()) / 2.0)
    out["surface"] = {
        "bbox_diagonal": diagonal,
        "hausdorff": hausdorff, "hausdorff_rel": hausdorff / diagonal,
        "hausdorff_a_to_b": float(d_ab.max()), "hausdorff_b_to_a": float(d_ba.max()),
        "mean_distance": mean, "mean_distance_rel": mean / diagonal,
        "normal_angle_deg": {"mean": float(angles.mean()), "p95": float(np.percentile(angles, 95)),
                             "max": float(angles.max())},
        "samples": int(len(d_ab) + len(d_ba)),
    }
    return out
