"""UsdSkel skinned meshes posed at the bake frame rate: blend shapes, then linear blend skinning.

Spec 7.10 (TLoop of frames): HoloWeb has no skeleton, so a skinned mesh is
drawn as frames of posed geometry, like the glTF importer's skins
(`gltf_animation`).  pxr does the posing that UsdSkel defines:

- `UsdSkel.Cache` finds the skinning targets under a SkelRoot.  Many files
  (tinyusdz, older exporters) bind with `skel:skeleton` and `primvars:skel:*`
  but never apply `SkelBindingAPI`, which pxr then ignores; the API is applied
  in the session layer first (cleared afterwards), so those meshes pose too.
- Per frame: blend shape weights from the SkelAnimation (`UsdSkel.BlendShapeQuery`
  deforms the points, inbetweens included), then `SkinningQuery.ComputeSkinnedPoints`
  with the skeleton's skinning transforms (joint order mapping, geomBindTransform
  and the skinning method are pxr's).  The result is in skeleton space; the
  skeleton's local-to-world puts it in stage space (the skinned prim's own
  transform does not apply, as UsdSkel says).
- Normals: pxr has no skinned normals in Python, so each point's normal map
  is the linear part of its blended matrix (geomBind, the weighted sum of its
  joints' skinning transforms, the skeleton's world), vectorized with numpy;
  normals are renormalized (the usual LBS approximation).

Frames are stage-space, so the reader hangs them on a new root
``<mesh>#skinned`` with an identity matrix (as the glTF importer does).
A mesh of a PointInstancer prototype or an LOD level is drawn where its
copy or level is, so its frames are moved into the mesh's own space
(`to_local`) and stay on its node: skeleton and mesh in one prototype give
a pose that is the prototype's own, shared by every instance (spec 9.1).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel

_SKEL_PROPERTY_PREFIXES = ("skel:", "primvars:skel:")


@dataclasses.dataclass(eq=False)
class PosedFrame:
    """One pose of a skinned mesh: stage-space points (P,3) and per-point normal maps (P,3,3),
    row vectors (``n @ linear[p]``)."""

    code: float
    points: np.ndarray
    linear: np.ndarray


class SkelPoser:
    """Poses every skinning target under a SkelRoot at given time codes."""

    def __init__(self, stage):
        self.stage = stage

    def targets(self, root_prim) -> list:
        """(skeleton query, skinning query) of every mesh bound under the SkelRoot `root_prim`."""
        cache = UsdSkel.Cache()
        root = UsdSkel.Root(root_prim)
        predicate = Usd.TraverseInstanceProxies()
        cache.Populate(root, predicate)
        out = []
        for binding in cache.ComputeSkelBindings(root, predicate):
            skel_query = cache.GetSkelQuery(binding.GetSkeleton())
            for target in binding.GetSkinningTargets():
                if target.GetPrim().IsA(UsdGeom.Mesh) and target.HasJointInfluences():
                    out.append((skel_query, target))
        return out

    @staticmethod
    def apply_binding_api(root_prim) -> None:
        """Apply SkelBindingAPI (in the current edit target) to prims that bind without it."""
        for prim in Usd.PrimRange(root_prim, Usd.TraverseInstanceProxies()):
            if prim.IsInstanceProxy() or prim.HasAPI(UsdSkel.BindingAPI):
                continue
            if any(p.GetName().startswith(_SKEL_PROPERTY_PREFIXES) for p in prim.GetAuthoredProperties()):
                UsdSkel.BindingAPI.Apply(prim)


def time_samples(skel_query, target) -> list[float]:
    """Time codes at which the pose of `target` is authored (joints, blend weights, points)."""
    codes = set()
    anim = skel_query.GetAnimQuery()
    if anim:
        codes.update(anim.GetJointTransformTimeSamples())
        codes.update(anim.GetBlendShapeWeightTimeSamples())
    codes.update(UsdGeom.Mesh(target.GetPrim()).GetPointsAttr().GetTimeSamples())
    return sorted(float(c) for c in codes)


def pose(skel_query, target, codes) -> list[PosedFrame]:
    """The mesh of `target` posed at each time code in `codes` (module docstring)."""
    prim = target.GetPrim()
    points_attr = UsdGeom.Mesh(prim).GetPointsAttr()
    blend = _BlendShapes(skel_query, target)
    frames = []
    for code in codes:
        time = Usd.TimeCode(float(code))
        points = points_attr.Get(time)
        if points is None:
            return []
        points = blend.deform(points, time)
        xforms = skel_query.ComputeSkinningTransforms(time)
        if not target.ComputeSkinnedPoints(xforms, points, time):
            return []
        world = _rows(skel_query.GetSkeleton().ComputeLocalToWorldTransform(time))
        skinned = np.asarray(points, dtype=np.float64)
        # a corrupt transform (1e999 in a bind matrix) gives non-finite products: the mesh reader
        # skips non-finite points (HW-W-USD-TOPOLOGY); numpy's warnings would go to stderr
        with np.errstate(invalid="ignore", over="ignore"):
            stage_points = skinned @ world[:3, :3] + world[3, :3]
            linear = _normal_maps(skel_query, target, xforms, len(skinned), time) @ world[:3, :3]
        frames.append(PosedFrame(float(code), stage_points, linear))
    return frames


class _BlendShapes:
    """Blend-shape deformation of one skinning target (no-op without blend shapes)."""

    def __init__(self, skel_query, target):
        self.anim = skel_query.GetAnimQuery()
        self.query = None
        if not (target.HasBlendShapes() and self.anim):
            return
        self.query = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(target.GetPrim()))
        self.mapper = target.GetBlendShapeMapper()
        self.point_indices = self.query.ComputeBlendShapePointIndices()
        self.offsets = self.query.ComputeSubShapePointOffsets()

    def deform(self, points, time):
        if self.query is None:
            return points
        weights = self.anim.ComputeBlendShapeWeights(time)
        if weights is None:
            return points
        if self.mapper is not None and not self.mapper.IsNull():
            weights = self.mapper.Remap(weights)
        sub_weights, shape_indices, sub_indices = self.query.ComputeSubShapeWeights(weights)
        self.query.ComputeDeformedPoints(sub_weights, shape_indices, sub_indices, self.point_indices,
                                         self.offsets, points)
        return points


def to_local(frames: list[PosedFrame], prim) -> list[PosedFrame]:
    """Stage-space frames in the space of the mesh prim `prim` (its own transform at each frame's
    time undone), for a node that carries the mesh's transform itself."""
    out = []
    for f in frames:
        world = _rows(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode(f.code)))
        linear = world[:3, :3]
        if not np.all(np.isfinite(world)) or abs(np.linalg.det(linear)) < 1e-300:
            return []
        points = (f.points - world[3, :3]) @ np.linalg.inv(linear)
        # normals map by the inverse transpose: n_stage = n_local @ inv(W)^T, so n_local = n_stage @ W^T
        out.append(PosedFrame(f.code, points, f.linear @ linear.T))
    return out


def in_template(target_prim, root_prim, lod_name) -> bool:
    """Whether a skinned mesh lies, below its SkelRoot `root_prim` (included), in a PointInstancer
    or a prim with a variant set named like LOD (`lod_name`): it is read with that prototype or
    level, in its own space, not on the stage."""
    prim = target_prim.GetParent()
    while prim and prim.IsValid():
        if prim.GetTypeName() == "PointInstancer" or any(lod_name.search(n)
                                                         for n in prim.GetVariantSets().GetNames()):
            return True
        if prim == root_prim or prim.IsPseudoRoot():
            return False
        prim = prim.GetParent()
    return False


def _rows(matrix) -> np.ndarray:
    """Gf.Matrix4d as a numpy 4x4 in USD's row-vector convention (translation in the last row)."""
    return np.array(matrix, dtype=np.float64).reshape(4, 4)


def _normal_maps(skel_query, target, xforms, count: int, time) -> np.ndarray:
    """(count, 3, 3): geomBind x (weighted sum of the joints' skinning transforms), linear parts."""
    mats = np.array([_rows(m)[:3, :3] for m in xforms], dtype=np.float64).reshape(-1, 3, 3)
    order = target.GetJointOrder()
    if order is not None:  # the mesh lists its own joints: map them to the skeleton's
        index = {str(name): i for i, name in enumerate(skel_query.GetJointOrder())}
        mats = np.stack([mats[index[str(n)]] if str(n) in index else np.eye(3) for n in order]) \
            if len(order) else np.eye(3)[None]
    bind = _rows(target.GetGeomBindTransform(time))[:3, :3]
    influences = target.ComputeVaryingJointInfluences(count, time)
    if not influences:
        return np.broadcast_to(bind, (count, 3, 3)).copy()
    indices, weights = (np.asarray(v) for v in influences)
    per = target.GetNumInfluencesPerComponent()
    if per < 1 or not len(mats) or indices.size != count * per or weights.size != count * per:
        return np.broadcast_to(bind, (count, 3, 3)).copy()   # pxr refuses such influences too
    indices = np.clip(indices.reshape(count, per), 0, len(mats) - 1)
    weights = weights.reshape(count, per).astype(np.float64)
    blended = np.einsum("pk,pkij->pij", weights, mats[indices])
    return bind @ blended


def has_skel_binding(prim) -> bool:
    """Whether a prim carries UsdSkel binding properties (skinned in a SkelRoot, or meant to be)."""
    return any(p.GetName().startswith(_SKEL_PROPERTY_PREFIXES) for p in prim.GetAuthoredProperties()) \
        or prim.HasAPI(UsdSkel.BindingAPI)

