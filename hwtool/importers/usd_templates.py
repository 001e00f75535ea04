"""Subtrees the USD walk reads as templates: PointInstancer prototypes and LOD variant levels
(the `TemplateSubtrees` side of `usd._UsdReader`).

Spec 9.1 (prototypes and instances), 7.4-7.7 (moving instances), 7.13 (LOD).
A template is a prim's subtree read once, apart from the stage's own walk, and
then used several times (each instance of a PointInstancer, `usd_prototypes`
makes one shared mesh or one Prototype of it) or switched (each variant of a
variant set named like LOD, one LOD level each).  Why apart from the walk:
these prims do not draw their children where they stand, and what they draw
instead (holders, levels, switch distances, instance motion) is this module's
whole business; `usd_instancer` computes the instance matrices and names.

A mixin: it reads and fills the reader's state (`options`, `diag`, `stage`,
`rest_time`, `templates`, `instanced`, `nested`, `gathered`, `tracks`,
`variant_key`, `wrapped`) and uses its `_walk`, `_geometry`, `_session` and `_once`.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
from pxr import Usd, UsdGeom  # imported only to read USD

from .scenebuild_source import SourceNode
from .usd_instancer import MAX_MATRICES as MAX_INSTANCE_MATRICES
from .usd_instancer import instance_matrices, instance_names, matrix_tracks, sample_times
from .usd_prototypes import holds_light_or_camera, prototype_mesh, wrap_prototype
from .usd_stage import attr_value

LOD_NAME = re.compile(r"(^|[^a-z])(lod|levelofdetail|levels?_?of_?detail)", re.IGNORECASE)


class TemplateSubtrees:
    """The PointInstancer and LOD-variant methods of `usd._UsdReader`."""

    def _point_instancer(self, prim, node) -> None:
        """One holder per instance drawing the prototype's meshes gathered into one shared mesh (so
        one Prototype and an Instance per instance, spec 9.1; `usd_prototypes`), or a copy of the
        prototype's subtree when it holds more than still transforms over meshes (meshes shared one
        by one).  Holders are named ``<instancer>#<i>``, or by the instancer's
        ``customData["holoweb:instanceNames"]`` (hwtool's USD export)."""
        pi = UsdGeom.PointInstancer(prim)
        targets = pi.GetPrototypesRel().GetTargets()
        # a prototype that holds this instancer (itself, an ancestor, or a prototype being read
        # above it) would draw itself for ever: not drawn, said so
        cyclic = [t for t in targets if prim.GetPath().HasPrefix(t) or t in self.instanced]
        if cyclic:
            self.diag.warn("HW-W-USD-INSTANCER", "PointInstancer prototypes that contain the instancer "
                           f"are not drawn: {', '.join(map(str, cyclic))}", str(prim.GetPath()))
        with self._session():  # one session: the skinning targets of a SkelRoot are found once
            protos = [None if t in cyclic else self._template(self.stage.GetPrimAtPath(t), instanced=True)
                      for t in targets]
        indices = np.asarray(attr_value(pi.GetProtoIndicesAttr(), self.rest_time) or [], dtype=np.int64)
        if not len(indices):
            return
        # the prototype's own transform is on its copied root (or on each holder); the
        # mask is applied below, so the transforms stay aligned with protoIndices
        mats = instance_matrices(pi, self.rest_time)
        if len(mats) != len(indices):
            self.diag.warn("HW-W-USD-INSTANCER", "PointInstancer transforms do not match its "
                           "protoIndices; instancer skipped", str(prim.GetPath()))
            return
        mask = pi.ComputeMaskAtTime(self.rest_time)
        moves = self._instance_motion(pi, indices, mask)
        names = instance_names(prim)
        meshes = [None if p is None else prototype_mesh(p, self.nested, self.gathered) for p in protos]
        for i, (proto, m) in enumerate(zip(indices, mats)):
            if proto < 0 or proto >= len(protos) or protos[proto] is None:
                continue
            if mask is not None and len(mask) and not mask[i]:
                continue
            name = names[i] if i < len(names) and names[i] else f"{prim.GetName()}#{i}"
            holder = SourceNode(name=name, matrix=m, path=f"{prim.GetPath()}[{i}]")
            inner = np.eye(4)
            if meshes[proto] is not None:
                inner, holder.mesh = meshes[proto]
                with np.errstate(invalid="ignore", over="ignore"):   # non-finite: scenebuild refuses it
                    holder.matrix = m @ inner
            elif holds_light_or_camera(protos[proto]):
                holder.children.append(_copy_tree(protos[proto]))
                self._once(f"prototype {targets[proto]}", "HW-I-USD-PROTOTYPE",
                           "a PointInstancer prototype holds lights or cameras: it is copied under each "
                           "instance (a Light is a handle on one numbered light source, a TeleportTarget "
                           "one place: spec 8.2-8.4), each mesh shared by itself", prim, info=True)
            else:   # one Prototype after the build (`usd_prototypes.share_prototypes`)
                holder.children.append(wrap_prototype([_copy_tree(protos[proto])], protos[proto].name,
                                                      holder.path))
                self.wrapped = True
            if moves is not None:
                with np.errstate(invalid="ignore", over="ignore"):   # overflow: non-finite, refused downstream
                    moved = moves[1][:, i] @ inner
                holder.tracks = matrix_tracks(moves[0], moved)
                self.tracks.extend(holder.tracks)
            node.children.append(holder)

    def _instance_motion(self, pi, indices, mask):
        """(time codes, (K, N, 4, 4) matrices) of an instancer whose instances move (spec 7.4-7.7),
        else None.  Instances that appear, vanish or change prototype over time cannot be
        expressed (a HoloWeb scene's nodes are fixed): they keep the rest pose, with a warning."""
        times = sample_times(pi)
        if not len(times):
            return None
        where = str(pi.GetPath())
        if len(times) * len(indices) > MAX_INSTANCE_MATRICES:
            self.diag.warn("HW-W-USD-INSTANCER", f"{len(times)} samples of {len(indices)} moving instances "
                           f"exceed {MAX_INSTANCE_MATRICES} matrices; imported in the rest pose", where)
            return None
        frames = []
        for code in times:
            t = Usd.TimeCode(float(code))
            now = np.asarray(attr_value(pi.GetProtoIndicesAttr(), t) or [], dtype=np.int64)
            shown = pi.ComputeMaskAtTime(t)
            mats = instance_matrices(pi, t)
            if (len(mats) != len(indices) or not np.array_equal(now, indices)
                    or not np.array_equal(np.asarray(shown if shown is not None else [], dtype=bool),
                                          np.asarray(mask if mask is not None else [], dtype=bool))):
                self.diag.warn("HW-W-USD-INSTANCER", "PointInstancer instances appear, vanish or change "
                               "prototype over time; imported in the rest pose", where)
                return None
            frames.append(mats)
        stacked = np.array(frames, dtype=np.float64)
        if not np.all(np.isfinite(stacked)):
            self.diag.warn("HW-W-USD-XFORM", "PointInstancer has non-finite instance transforms over time; "
                           "imported without its animation", where)
            return None
        self.diag.info("HW-I-USD-INSTANCER", f"{len(indices)} moving instances sampled at {len(times)} "
                       "time codes", where)
        return times, stacked

    def _template(self, prim, instanced: bool = False):
        """A prototype subtree as SourceNodes (meshes shared through the cache); `instanced`: the
        root of a PointInstancer prototype (skinned meshes below must keep their skeleton inside)."""
        if not prim or not prim.IsValid():
            return None
        # prototypes are often `over`s (not defined), so: active, loaded, not abstract
        predicate = Usd.TraverseInstanceProxies(Usd.PrimIsActive & Usd.PrimIsLoaded
                                                & ~Usd.PrimIsAbstract)
        self.templates += 1
        if instanced:
            self.instanced.append(prim.GetPath())
        try:
            holder = self._walk([prim], predicate)
        finally:
            self.templates -= 1
            if instanced:
                self.instanced.pop()
        return holder[0] if holder else None

    # -- variants named like LOD ---------------------------------------------------------------
    def _variants(self, prim, node) -> None:
        """A variant set named like LOD becomes LOD levels, finest first (spec 7.13)."""
        vsets = prim.GetVariantSets()
        names = vsets.GetNames()
        if not names:
            return
        lod_sets = [n for n in names if LOD_NAME.search(n)]
        others = [n for n in names if n not in lod_sets]
        if others:
            listed = ", ".join(f"{n}={vsets.GetVariantSet(n).GetVariantSelection() or '(none)'}"
                               for n in others)
            self.diag.info("HW-I-USD-VARIANTS", f"variant sets keep their selection: {listed}",
                           str(prim.GetPath()))
        if not lod_sets:
            return
        vset = vsets.GetVariantSet(lod_sets[0])
        choices = sorted(vset.GetVariantNames(), key=_natural)
        if len(choices) < 2:
            return
        selected = vset.GetVariantSelection()
        levels = []
        predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
        with self._session():
            for choice in choices:
                vset.SetVariantSelection(choice)
                self.variant_key = f"{prim.GetPath()}{{{lod_sets[0]}={choice}}}"
                p = self.stage.GetPrimAtPath(prim.GetPath())
                kids = [sub for sub in map(self._template, p.GetFilteredChildren(predicate))
                        if sub is not None]
                levels.append(SourceNode(name=f"{prim.GetName()} {choice}", mesh=self._geometry(p),
                                         children=kids, path=f"{prim.GetPath()}{{{choice}}}"))
            vset.SetVariantSelection(selected)
            self.variant_key = ""
        node.mesh, node.children = levels[0].mesh, levels[0].children
        node.lod_levels = levels[1:]
        # USD has no switch distances: screen coverages halve per level; the last never culls;
        # hwtool's export keeps the LOD operator's distances in customData
        node.lod_coverage = [0.5 ** (i + 1) for i in range(len(levels) - 1)] + [0.0]
        node.lod_distances = _lod_distances(prim, len(levels))
        self.diag.info("HW-I-USD-LOD", f"variant set '{lod_sets[0]}' ({', '.join(choices)}) "
                       "imported as LOD levels, finest first", str(prim.GetPath()))


def _natural(name: str):
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", name)]


def _lod_distances(prim, levels: int) -> tuple[float, ...]:
    """The LOD switch distances hwtool's USD export keeps in ``customData["holoweb:lodDistances"]``
    (spec 7.13: finite, >= 0, decreasing, at least one per level); () when absent or unusable."""
    value = prim.GetCustomDataByKey("holoweb:lodDistances")
    if value is None or isinstance(value, (str, bytes, dict)):
        return ()
    try:
        distances = tuple(float(d) for d in value)
    except (TypeError, ValueError):
        return ()
    ok = (len(distances) >= levels and all(math.isfinite(d) and d >= 0 for d in distances)
          and all(a >= b for a, b in zip(distances, distances[1:])))
    return distances if ok else ()


def _copy_tree(node):
    """A fresh copy of a SourceNode tree that shares the meshes (for instances)."""
    root = dataclasses.replace(node, children=[])
    stack = [(node, root)]
    while stack:
        src, dst = stack.pop()
        for child in src.children:
            copy = dataclasses.replace(child, children=[])
            dst.children.append(copy)
            stack.append((child, copy))
    return root
