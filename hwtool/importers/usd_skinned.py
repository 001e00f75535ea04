"""Where the USD walk puts skinned meshes (UsdSkel): the `SkinnedMeshes` side of `usd._UsdReader`.

Spec 7.10 (TLoop frames), 9.1 (prototypes), 7.13 (LOD levels).  `usd_skel`
poses a mesh with UsdSkel's own queries; this module decides in which space
and on which node the posed mesh or its baked frames go: a SkelRoot's meshes
are posed in stage space once and drawn on a ``<mesh>#skinned`` root, while a
mesh inside a PointInstancer prototype or an LOD level is posed in its own
node's space, once, so that every copy or level shares it.  Why apart from the
walk: the rules of when a pose belongs to a copy (skeleton inside or outside
the prototype) are their own idea, and the walk only asks "is this mesh
skinned".

A mixin: it reads and fills the reader's state (`options`, `diag`, `stage`,
`templates`, `instanced`, `skinned`, `skinned_roots`, `skel_targets`, `posed`,
`baked`, `variant_key`, `geometry`) and uses its `_session`, `_bake_codes`, `_check_bake`
and `_once`.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel  # imported only to read USD

from .scenebuild_source import BakedFrames, SourceMesh, SourceNode
from .usd_skel import SkelPoser, in_template, pose, time_samples, to_local
from .usd_templates import LOD_NAME


class SkinnedMeshes:
    """The UsdSkel methods of `usd._UsdReader`."""

    def _skel_root(self, prim) -> None:
        """Pose every mesh skinned under this SkelRoot (`usd_skel`); `_skinned` uses the frames."""
        if not self.options.bake:
            self._once("skel", "HW-W-USD-SKEL", "skinned meshes (UsdSkel) not baked (--no-bake): "
                       "imported in their rest pose", prim)
            return
        if self.templates:  # its meshes are posed one by one in their own space (`_skinned_in_template`)
            return
        with self._session():
            for skel_query, target in self._skel_targets(prim):
                if in_template(target.GetPrim(), prim, LOD_NAME):
                    continue  # read (and posed) with its prototype or LOD level
                frames = self._pose(skel_query, target)
                if frames:
                    self.skinned[str(target.GetPrim().GetPath())] = frames

    def _skel_targets(self, root_prim) -> list:
        """(skeleton query, skinning query) of the meshes skinned under a SkelRoot, in a session."""
        key = self.variant_key + str(root_prim.GetPath())
        if key not in self.skel_targets:
            SkelPoser.apply_binding_api(root_prim)
            self.skel_targets[key] = SkelPoser(self.stage).targets(root_prim)
        return self.skel_targets[key]

    def _pose(self, skel_query, target) -> list:
        """Stage-space frames of one skinned mesh at the bake rate (one frame if it does not move)."""
        path = str(target.GetPrim().GetPath())
        samples = time_samples(skel_query, target)
        codes = self._bake_codes(samples, path) if len(samples) >= 2 else [self.rest_time.GetValue()]
        self._check_bake(len(codes), UsdGeom.Mesh(target.GetPrim()).GetPointsAttr(), path)
        return pose(skel_query, target, codes)

    def _skinned_in_template(self, prim, node) -> None:
        """A skinned mesh of a PointInstancer prototype or an LOD level, posed in its own node's
        space (`usd_skel.to_local`), once: the posed mesh, or its frames (a TLoop, spec 7.10),
        shared by every copy of the prototype (spec 9.1) and switched with its level (7.13).

        Not posed (rest pose, HW-W-USD-SKEL): --no-bake; no SkelRoot above it; a prototype's
        mesh bound to a skeleton, or under a SkelRoot, outside that prototype (one skeleton placed
        in the stage, the mesh copied per instance: no pose belongs to the copies; and UsdSkel
        itself does not skin through an instancer)."""
        where = str(prim.GetPath())
        if not self.options.bake:
            self._once("skel", "HW-W-USD-SKEL", "skinned meshes (UsdSkel) not baked (--no-bake): "
                       "imported in their rest pose", prim)
            return
        key = self.variant_key + where
        if key in self.posed:
            node.mesh, node.baked = self.posed[key]
            return
        root = UsdSkel.Root.Find(prim)
        scope = self.instanced[-1] if self.instanced else None
        if root and scope is not None and not root.GetPath().HasPrefix(scope):
            self.diag.warn("HW-W-USD-SKEL", f"skinned mesh of PointInstancer prototype <{scope}> has its "
                           f"SkelRoot <{root.GetPath()}> outside that prototype (UsdSkel does not skin "
                           "through an instancer); imported in its rest pose", where)
            return
        with self._session():
            found = [(q, t) for q, t in (self._skel_targets(root.GetPrim()) if root else [])
                     if t.GetPrim().GetPath() == prim.GetPath()]
            if not found:
                self._once("skel", "HW-W-USD-SKEL", "a mesh binds a skeleton outside a SkelRoot (or "
                           "with nothing to bind); imported in its rest pose", prim)
                return
            skel_query, target = found[0]
            skeleton = skel_query.GetSkeleton().GetPrim()
            if scope is not None and not _skeleton_inside(skeleton, prim, scope):
                self.diag.warn("HW-W-USD-SKEL", f"skinned mesh of PointInstancer prototype <{scope}> is "
                               f"bound to skeleton <{skeleton.GetPath()}> outside that prototype: its pose "
                               "is the skeleton's, not each instance's; imported in its rest pose", where)
                return
            # a skeleton in a native instance is posed in its prototype's space: so is the mesh
            space = prim.GetPrimInPrototype() if skeleton.IsInPrototype() and prim.IsInstanceProxy() else prim
            frames = to_local(self._pose(skel_query, target), space)
        if not frames:
            return
        meshes = self._posed_meshes(prim, frames)
        if len(meshes) > 1:
            node.mesh, node.baked = None, BakedFrames(times=np.array([f.code for f in frames]), frames=meshes)
            self.baked.append(node.baked)
            self.diag.info("HW-I-USD-SKEL", f"skinned mesh baked to {len(meshes)} frames in its own space",
                           where)
        else:
            node.mesh = meshes[0]
        self.posed[key] = (node.mesh, node.baked)

    def _posed_meshes(self, prim, frames) -> list:
        """The mesh prim read in each posed frame (each named like the mesh: the frame groups,
        ``<node>#frame<K>``, say which frame)."""
        name = prim.GetName()
        return [SourceMesh(name=name,
                           primitives=self.geometry.mesh(prim, Usd.TimeCode(f.code), with_tracks=False,
                                                         posed=f))
                for f in frames]

    def _skinned(self, prim, node) -> None:
        """The posed frames of a skinned mesh on a stage-space root `<mesh>#skinned` (spec 7.10)."""
        where = str(prim.GetPath())
        frames = self.skinned.pop(where)
        name = prim.GetName()
        meshes = self._posed_meshes(prim, frames)
        holder = SourceNode(name=f"{name}#skinned", path=where)
        if len(meshes) > 1:
            holder.baked = BakedFrames(times=np.array([f.code for f in frames]), frames=meshes)
            self.baked.append(holder.baked)
            self.diag.info("HW-I-USD-SKEL", f"skinned mesh baked to {len(meshes)} frames", where)
        else:
            holder.mesh = meshes[0]
        node.mesh = None
        self.skinned_roots.append(holder)


def _skeleton_inside(skeleton, prim, scope) -> bool:
    """Whether the skeleton prim lies inside the PointInstancer prototype rooted at `scope`; a
    skeleton inside a native instance there is named in that instance's prototype namespace."""
    if skeleton.GetPath().HasPrefix(scope):
        return True
    p = prim
    while p and p.IsValid() and not p.IsPseudoRoot():
        if p.IsInstance():
            return p.GetPath().HasPrefix(scope) and skeleton.GetPath().HasPrefix(p.GetPrototype().GetPath())
        p = p.GetParent()
    return False
