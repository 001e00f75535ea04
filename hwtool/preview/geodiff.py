"""How far two scenes' surfaces are apart (the geometric half of `hwtool diff`).

Both scenes are evaluated at time 0 without a viewer (finest LOD levels,
immediate links, transforms applied, `evaluate.py`), and their triangles
pooled.  Each surface is sampled (area-weighted, a fixed seed, plus every
vertex) and every sample's nearest point on the *other* surface is found
exactly: a k-d tree over the other side's triangle centroids gives candidate
triangles, `trimesh.triangles.closest_point` the exact point on each, and a
second tree over the other side's samples bounds the answer for triangles
larger than their neighbourhood.  From these:

- symmetric Hausdorff distance (max of the two directed maxima) and mean
  surface distance (mean of the two directed means), both also divided by
  the bounding-box diagonal of A;
- normal angle error: the angle between a sample's face normal and the normal
  of the nearest face on the other side, in degrees (mean, 95th percentile,
  max), orientation included (a flipped face counts 180);
- vertex and triangle counts, names present on one side only, and the
  animation length (latest end of any one-shot / cycle of any elemental
  operator, spec 7.1.3).
"""

from __future__ import annotations

import numpy as np

from ..model import LOD, ElementalOperator, Scene
from ..model.walk import iter_nodes
from .frame import Frame

SAMPLES = 20000
CANDIDATES = 12
SEED = 20261213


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


def _face_normals(tri_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cross = np.cross(tri_xyz[:, 1] - tri_xyz[:, 0], tri_xyz[:, 2] - tri_xyz[:, 0])
    area = np.linalg.norm(cross, axis=1)
    return cross / np.where(area > 0, area, 1.0)[:, None], area / 2.0


def sample_surface(vertices, triangles, count=SAMPLES, seed=SEED):
    """(points, face index of each) area-weighted on the triangles, plus the used vertices."""
    tri_xyz = vertices[triangles]
    _, area = _face_normals(tri_xyz)
    rng = np.random.default_rng(seed)
    if area.sum() <= 0:
        faces = np.zeros(0, dtype=np.int64)
        points = np.zeros((0, 3))
    else:
        faces = rng.choice(len(triangles), size=count, p=area / area.sum())
        r1, r2 = rng.random(count), rng.random(count)
        s = np.sqrt(r1)
        w = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
        points = np.einsum("ij,ijk->ik", w, tri_xyz[faces])
    corner_faces = np.repeat(np.arange(len(triangles)), 3)
    _, first = np.unique(triangles.reshape(-1), return_index=True)
    return (np.concatenate([points, vertices[triangles.reshape(-1)[first]]]),
            np.concatenate([faces, corner_faces[first]]))


def nearest_on_surface(points, vertices, triangles, other_samples=None):
    """(distance, nearest face) from each point to the triangle surface."""
    from scipy.spatial import cKDTree
    import trimesh.triangles as ttri

    tri_xyz = vertices[triangles]
    centroids = tri_xyz.mean(axis=1)
    k = min(CANDIDATES, len(triangles))
    _, cand = cKDTree(centroids).query(points, k=k)
    cand = cand.reshape(len(points), k)
    flat = cand.reshape(-1)
    closest = ttri.closest_point(tri_xyz[flat], np.repeat(points, k, axis=0))
    dist = np.linalg.norm(closest - np.repeat(points, k, axis=0), axis=1).reshape(len(points), k)
    best = dist.argmin(axis=1)
    distance = dist[np.arange(len(points)), best]
    face = cand[np.arange(len(points)), best]
    if other_samples is not None and len(other_samples[0]):
        sample_d, sample_i = cKDTree(other_samples[0]).query(points)
        better = sample_d < distance
        distance = np.where(better, sample_d, distance)
        face = np.where(better, other_samples[1][sample_i], face)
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
    if len(ta) == 0 or len(tb) == 0:
        out["surface"] = None
        return out
    lo = va.min(axis=0)
    diagonal = float(np.linalg.norm(va.max(axis=0) - lo)) or 1.0
    samples_a = sample_surface(va, ta)
    samples_b = sample_surface(vb, tb, seed=SEED + 1)
    d_ab, f_ab = nearest_on_surface(samples_a[0], vb, tb, samples_b)
    d_ba, f_ba = nearest_on_surface(samples_b[0], va, ta, samples_a)
    normals_a, _ = _face_normals(va[ta])
    normals_b, _ = _face_normals(vb[tb])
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
