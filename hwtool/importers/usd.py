"""USD importer (.usd, .usda, .usdc, .usdz) through usd-core: `read(path, options, diag) -> Scene`.

Spec: units and axes 4.1, transforms 4.2, groups 6.4, operators 7.1-7.13, cameras and
lights 8.1-8.4, prototypes and instances 9.1 (the mapping itself lives in scenebuild).

The composed stage (sublayers, references, payloads, variants, inherits all
resolved by pxr) is walked once, prim by prim, into a `SourceScene`; all
HoloWeb mapping rules then live in `scenebuild` (docs/import-mapping.md, "USD"):

- Xformable prims (Xform, Scope, gprims, ...) become nodes; their local
  matrix is `GetLocalTransformation` (every xformOp kind, pxr composes them),
  and a `resetXformStack` prim gets parent-inverse times its world matrix.
- Animated xformOps become translation/rotation/scale tracks: the local
  matrix is sampled at every authored time sample and every time code in
  between (rotation ops over many turns stay right), decomposed, and handed to
  scenebuild, which reduces them to linear operator segments.  Time 0 is the
  stage's startTimeCode (else the first sample); seconds = codes /
  timeCodesPerSecond; the clip is start..endTimeCode when authored.
- Mesh, Points, BasisCurves and implicit gprims: `usd_mesh`; materials:
  `usd_material`.  A USD prototype is one HoloWeb Prototype with an Instance
  per use (spec 9.1; `usd_prototypes`): the meshes below an instanceable prim
  (read once, through its instance proxies) or below a PointInstancer
  prototype are gathered, with their transforms relative to the prototype
  root, into one mesh that every use draws, and each use becomes one Instance
  node with the use's name and transform.  A prototype holding animation,
  baked frames, LOD or nested instances is one Prototype of nodes instead
  (its operators inside, spec 7.1, 9.1; `usd_prototypes.share_prototypes`);
  one holding lights or cameras keeps its nodes under each use (a Light is a
  handle on one numbered light source, spec 8.3-8.4), each mesh still read
  once and shared.  PointInstancer
  instances keep the names hwtool's export puts in
  ``customData["holoweb:instanceNames"]``; its own children are prototypes,
  not drawn themselves; moving instances are animated (`usd_instancer`).
- UsdLux lights and cameras: `usd_lux` (area lights approximated, with a
  warning); a light prim invisible by itself is a light switched off.
- Time-sampled visibility of siblings shown one at a time (as hwtool writes
  a TLoop's frames) becomes a TLoop again (`usd_visibility`).
- A variant set whose name says LOD (``LOD``, ``lod``, ``levelOfDetail``...)
  becomes LOD levels, one per variant in name order (finest first), each with
  its own subtree (switch distances from hwtool's customData when there).
  Other variant sets keep their selection.
- Units: metersPerUnit and upAxis go to scenebuild (Z-up turned to +Y up);
  an X-up stage is turned here.  Skinned meshes (UsdSkel, blend shapes
  included) are posed by `usd_skel` and, when the skeleton animates, baked into
  frames at `options.bake_fps` on a ``<mesh>#skinned`` root (a TLoop, spec
  7.10); inside a PointInstancer prototype or an LOD level they are posed in
  the mesh's own space on its own node instead, once, and an instancer's
  copies draw one set of frames through one Prototype (scenebuild places
  baked frames used by several nodes like a reused mesh);
  ``--no-bake`` keeps the rest pose with a warning.  Invisible prims and
  guide/proxy purposes are skipped.

pxr errors are caught and re-raised as one-line FormatErrors; its warnings
become hwtool warnings instead of stderr chatter (`usd_stage`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pxr import Pcp, Tf, Usd, UsdGeom, UsdLux, UsdShade  # this module is imported only to read USD

from ..diagnostics import Diagnostics
from ..errors import FormatError, HwError, LimitError
from .scenebuild import build_scene
from .scenebuild_source import BakedFrames, SourceMesh, SourceNode, SourceScene
from .usd_instancer import matrix_tracks
from .usd_lux import camera, light
from .usd_material import MaterialTable
from .usd_mesh import MeshReader
from .usd_prototypes import (collapse_instance_groups, gather_meshes, holds_light_or_camera,
                             share_prototypes, wrap_prototype)
from .usd_skel import has_skel_binding
from .usd_skinned import SkinnedMeshes
from .usd_stage import (CRATE_CHATTER, CrateGuard, attr_value, ensure_hw_error, open_stage,
                        pxr_diagnostics, quiet_stderr, stage_metadata)
from .usd_templates import TemplateSubtrees
from .usd_visibility import Inherited, first_sample, switch_cycle

MAX_SAMPLES = 4000  # time samples per animated prim
MAX_FRAMES = 1000  # baked frames per deforming mesh
_SKIP_TYPES = {"Material", "Shader", "NodeGraph", "GeomSubset", "Skeleton", "SkelAnimation",
               "BlendShape", "RenderSettings", "RenderProduct", "RenderVar"}
_GPRIMS = {"Cube", "Sphere", "Cylinder", "Cone", "Capsule"}


def _matrix(gf_matrix) -> np.ndarray:
    """Gf.Matrix4d (row vectors, translation in the last row) -> column-vector 4x4."""
    return np.array(gf_matrix, dtype=np.float64).reshape(4, 4).T


class _UsdReader(SkinnedMeshes, TemplateSubtrees):
    """The walk over the composed stage, prim by prim, into a SourceScene; skinned meshes
    (`usd_skinned`), PointInstancers and LOD variant sets (`usd_templates`) are its mixins."""

    def __init__(self, stage, path: Path, options, diag: Diagnostics):
        self.stage = stage
        self.path = path
        self.options = options
        self.diag = diag
        self.meta = stage_metadata(stage, diag)
        self.rest_time = Usd.TimeCode(self.meta["start"]) if self.meta["start"] is not None \
            else Usd.TimeCode.EarliestTime()
        self.materials = MaterialTable(path.parent, options, diag, self.rest_time)
        self.geometry = MeshReader(diag, self.materials.material_of, options.limits.max_vertices)
        self.mesh_cache: dict[str, object] = {}
        self.baked_cache: dict[str, BakedFrames] = {}  # a prototype mesh's frames (`_deformation`)
        self.variant_key = ""  # set while reading inside a non-selected variant
        self.containers: set[int] = set()  # nodes whose prim had children (see `_prune`)
        self.tracks: list = []  # every track, times in time codes until `_retime`
        self.baked: list = []  # BakedFrames, times in time codes until `_retime`
        self.skinned: dict[str, list] = {}  # mesh prim path -> posed frames (`_skel_root`)
        self.skinned_roots: list = []  # `<mesh>#skinned` holders, stage-space
        self.templates = 0  # > 0 while reading a prototype or LOD-variant subtree (`_template`)
        self.instanced: list = []  # roots of the PointInstancer prototypes being read, innermost last
        self.sessions = 0  # depth of `_session` (the session layer is cleared when the last one ends)
        self.skel_targets: dict[str, list] = {}  # SkelRoot path -> targets, during one session
        self.posed: dict[str, tuple] = {}  # skinned template mesh -> (mesh, baked), read once
        self.wrapped = False  # prototype content marked for `usd_prototypes.share_prototypes`
        self.nested: set[int] = set()  # nodes of native instances (their meshes are shared beyond them)
        self.gathered: dict = {}  # a prototype's meshes gathered into one (`usd_prototypes.gather_meshes`)
        self.prototype_names: dict[str, str] = {}  # native instance prototype -> the name it is known by
        self.switched: set[str] = set()  # prims shown one at a time by a TLoop (`_visibility`)
        self.inherited = Inherited(self.rest_time, self.switched)
        self.switches: list = []  # (node, prim, time code of its time 0) of each such TLoop
        self.node_count = 0
        self.warned: set[str] = set()

    # -- the walk ------------------------------------------------------------------------------
    def build(self):
        predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
        roots = self._walk(self.stage.GetPseudoRoot().GetFilteredChildren(predicate), predicate)
        roots = _prune(roots + self.skinned_roots, self.containers)
        up = self.meta["up_axis"]
        if up == "X":  # turn X-up to Y-up here; scenebuild knows Y and Z
            turn = np.array([[0, -1.0, 0, 0], [1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])  # +X -> +Y
            roots = [SourceNode(name=self.path.stem, matrix=turn, children=roots, path="/")]
            up = "Y"
        clip = self._retime()
        return SourceScene(name=self.path.stem, roots=roots, materials=self.materials.materials,
                           textures=self.materials.textures,
                           meters_per_unit=self.meta["meters_per_unit"], up_axis=up,
                           clip_length=clip, extras={"usd": {"timeCodesPerSecond": self.meta["tcps"]}})

    def _walk(self, prims, predicate) -> list:
        """The SourceNodes of `prims` and of the prims below them (spec 6.4), parents first.

        A PointInstancer's children are its prototypes and an LOD variant set's children its
        levels (read by `_point_instancer` and `_variants`); a native instance's subtree, read
        through its instance proxies, is then made one shared mesh where it can be (`_share`)."""
        top: list = []
        stack = [(prim, top, None) for prim in reversed(prims)]
        while stack:
            prim, out, instance = stack.pop()
            if instance is not None:   # the whole subtree of the native instance is read
                self._share(*instance)
                continue
            node = self._node(prim)
            if node is None:
                continue
            out.append(node)
            if prim.GetTypeName() == "PointInstancer" or node.lod_levels:
                continue
            kids = prim.GetFilteredChildren(predicate)
            if kids:
                self.containers.add(id(node))
            if prim.IsInstance():
                self.nested.add(id(node))
                stack.append((None, None, (node, prim)))
            stack.extend((c, node.children, None) for c in reversed(kids))
        return top

    def _share(self, node, prim) -> None:
        """A native instance's prototype as one mesh shared by every instance: one Prototype, one
        Instance per use (spec 9.1; `usd_prototypes`).  A prototype holding more than still
        transforms over meshes keeps its nodes under each instance, each mesh shared by itself."""
        mesh = gather_meshes(node, self._prototype_name(prim), self.nested, self.gathered)
        if mesh is not None:
            node.mesh, node.children = mesh, []
        elif node.children and any(map(holds_light_or_camera, node.children)):
            self._once(f"prototype {prim.GetPrototype().GetPath()}", "HW-I-USD-PROTOTYPE",
                       "the prototype of an instanceable prim holds lights or cameras: its nodes are "
                       "kept under each instance (a Light is a handle on one numbered light source, a "
                       "TeleportTarget one place: spec 8.2-8.4), each mesh shared by itself", prim, info=True)
        elif node.children:   # animation, frames, LOD, nested instances: one Prototype after the build
            node.children = [wrap_prototype(node.children, self._prototype_name(prim), node.path)]
            self.wrapped = True

    def _prototype_name(self, prim) -> str:
        """What a native instance's prototype is called: the prim its reference or payload targets
        (``/World/Prototypes/tree`` -> ``tree``, as hwtool writes them), else the instance's name."""
        key = str(prim.GetPrototype().GetPath())
        if key not in self.prototype_names:
            name = prim.GetName()
            for arc in Usd.PrimCompositionQuery(prim).GetCompositionArcs():
                if not arc.IsAncestral() and arc.GetArcType() in (Pcp.ArcTypeReference, Pcp.ArcTypePayload):
                    target = arc.GetTargetPrimPath()
                    name = target.name if not target.isEmpty and target.name else name
                    break
            self.prototype_names[key] = name
        return self.prototype_names[key]

    def _node(self, prim):
        """The SourceNode of one prim (None: skipped), without its children (spec 6.4.2)."""
        kind = prim.GetTypeName()
        if kind in _SKIP_TYPES:
            return None
        imageable = UsdGeom.Imageable(prim)
        light_off = False
        if imageable:
            off = self.inherited.hidden(prim)
            light_off = off and self._switched_off_light(prim)
            if light_off:
                off = False   # a light switched off (as hwtool writes one): a Light with on/off false
            elif off:
                self._unswitched_visibility(prim)
                self._once("invisible", "HW-I-USD-INVISIBLE", "invisible prims are skipped", prim,
                           info=True)
                return None
            purpose = self.inherited.purpose(imageable)
            if purpose in (UsdGeom.Tokens.guide, UsdGeom.Tokens.proxy):
                return None
        self.node_count += 1
        if self.node_count > self.options.limits.max_nodes:
            raise LimitError(f"more than {self.options.limits.max_nodes} prims", code="HW-E-LIMIT-NODES")
        where = self.inherited.path(prim)
        node = SourceNode(name=prim.GetName(), path=where)
        if prim.IsA(UsdGeom.Xformable):
            node.matrix, node.tracks = self._transform(prim)
        node.mesh = self._geometry(prim)
        if node.mesh is not None and kind == "Mesh":
            if self.templates and has_skel_binding(prim):
                self._skinned_in_template(prim, node)
            elif where in self.skinned:
                self._skinned(prim, node)
            elif has_skel_binding(prim) and not prim.IsInstanceProxy():
                self._once("skel", "HW-W-USD-SKEL", "a mesh binds a skeleton outside a SkelRoot (or "
                           "with nothing to bind); imported in its rest pose", prim)
            else:
                self._deformation(prim, node)
        if kind == "PointInstancer":
            self._point_instancer(prim, node)
        elif kind == "Camera":
            node.camera = camera(prim, self.rest_time, self.diag)
        elif prim.HasAPI(UsdLux.LightAPI) or kind.endswith("Light"):
            node.light = light(prim, self.rest_time, self.diag)
            node.light.enabled = not light_off
        elif kind == "SkelRoot":
            self._skel_root(prim)
        self._variants(prim, node)
        if imageable:
            self._visibility(prim, node)
        return node

    def _visibility(self, prim, node) -> None:
        """Time-sampled visibility: children shown one at a time become a TLoop's frames (spec
        7.10, `usd_visibility`); any other visibility animation keeps the rest visibility, with a
        warning (HoloWeb switches only among a group's children)."""
        if prim.GetTypeName() != "PointInstancer" and not node.lod_levels and not prim.IsInstance():
            t0 = self.meta["start"]   # else the first sample: `_retime` counts again from its time 0
            node.switch = switch_cycle(prim, t0, self.meta["tcps"])
            if node.switch is not None:
                if t0 is None:
                    t0 = first_sample(prim)
                self.switched.update(str(c.GetPath()) for c in prim.GetChildren())
                self.inherited.forget()
                self.switches.append((node, prim, t0))
                return
        self._unswitched_visibility(prim)

    def _switched_off_light(self, prim) -> bool:
        """A light prim invisible by its own visibility (its parent shown): a light switched off."""
        if not (prim.HasAPI(UsdLux.LightAPI) or prim.GetTypeName().endswith("Light")):
            return False
        own = UsdGeom.Imageable(prim).GetVisibilityAttr().Get(self.rest_time)
        parent = prim.GetParent()
        return own == UsdGeom.Tokens.invisible and not (parent and not parent.IsPseudoRoot()
                                                        and self.inherited.hidden(parent))

    def _unswitched_visibility(self, prim) -> None:
        if len(UsdGeom.Imageable(prim).GetVisibilityAttr().GetTimeSamples()) > 1 and \
                (where := self.inherited.path(prim)) not in self.switched:
            self.diag.warn("HW-W-USD-VISIBILITY", "visibility animation not imported (HoloWeb switches "
                           "only between the children of a group, shown one at a time): drawn as at the "
                           "start", where)

    def _once(self, key, code, message, prim, info=False):
        if key in self.warned:
            return
        self.warned.add(key)
        (self.diag.info if info else self.diag.warn)(code, message, str(prim.GetPath()))

    # -- geometry ------------------------------------------------------------------------------
    def _geometry(self, prim):
        """The shared SourceMesh of a geometry prim (read once per prototype prim)."""
        kind = prim.GetTypeName()
        reader = {"Mesh": self.geometry.mesh, "Points": self.geometry.points,
                  "BasisCurves": self.geometry.curves}.get(kind)
        if reader is None and kind in _GPRIMS:
            reader = self.geometry.gprim
        if reader is None:
            return None
        key = self._shared_key(prim)
        if key not in self.mesh_cache:
            prims = reader(prim, self.rest_time)
            self.mesh_cache[key] = SourceMesh(name=prim.GetName(), primitives=prims) if prims else None
        return self.mesh_cache[key]

    def _shared_key(self, prim) -> str:
        """What a geometry prim's mesh (and baked frames) are cached by: its prim, or for an instance
        proxy its prim in the prototype -- shared by every instance, unless a binding outside the
        prototype gives it another material (bindings on the instanceable prim are inherited by its
        proxies)."""
        if prim.IsInstanceProxy():
            bound, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
            key = f"{prim.GetPrimInPrototype().GetPath()}|{bound.GetPath() if bound else ''}"
        else:
            key = str(prim.GetPath())
        return self.variant_key + key

    def _deformation(self, prim, node) -> None:
        """Time-sampled points: frames at `options.bake_fps` for a TLoop (spec 7.10), or rest pose.
        The frames of a mesh in a native instance's prototype are baked once for every instance."""
        if prim.IsInstanceProxy():
            shared = self.baked_cache.get(self._shared_key(prim))
            if shared is not None:
                node.baked, node.mesh = shared, None
                return
        points = UsdGeom.Mesh(prim).GetPointsAttr()
        samples = points.GetTimeSamples()
        if len(samples) < 2:
            return
        where = str(prim.GetPath())
        if not self.options.bake:
            self.diag.warn("HW-W-USD-DEFORM", "deforming points not baked (--no-bake): rest pose",
                           where)
            return
        codes = self._bake_codes(samples, where)
        self._check_bake(len(codes), points, where)
        frames = [SourceMesh(name=prim.GetName(),          # the frame groups say which frame
                             primitives=self.geometry.mesh(prim, Usd.TimeCode(float(c)),
                                                           with_tracks=False))
                  for c in codes]
        node.baked = BakedFrames(times=codes.copy(), frames=frames)
        node.mesh = None
        self.baked.append(node.baked)   # retimed once (`_retime`), however many nodes draw it
        if prim.IsInstanceProxy():
            self.baked_cache[self._shared_key(prim)] = node.baked
        self.diag.info("HW-I-USD-DEFORM", f"deforming points baked to {len(frames)} frames", where)

    def _bake_codes(self, samples, where: str) -> np.ndarray:
        """Time codes of the baked frames: `options.bake_fps` over the stage's time range (else the
        samples'), at most MAX_FRAMES."""
        lo, hi = self.meta["start"], self.meta["end"]
        if lo is None or hi is None or hi <= lo:
            lo, hi = float(samples[0]), float(samples[-1])
        seconds = (hi - lo) / self.meta["tcps"]
        count = int(round(seconds * self.options.bake_fps)) + 1
        if count > MAX_FRAMES:
            self.diag.warn("HW-W-USD-DEFORM", f"{count} frames at {self.options.bake_fps} fps "
                           f"capped to {MAX_FRAMES}", where)
            count = MAX_FRAMES
        return np.linspace(lo, hi, max(count, 2))

    def _check_bake(self, frames: int, points_attr, where: str) -> None:
        """HW-E-LIMIT-FRAMES when `frames` baked frames of a mesh would pass Limits.max_vertices, for
        deforming points as for skinned meshes: two time samples far apart bake MAX_FRAMES frames
        (a 2,562-point mesh: 570 MB), so the bake is bounded by the cap, not by the file's size."""
        vertices = frames * len(attr_value(points_attr, self.rest_time) or ())
        if vertices > self.options.limits.max_vertices:
            raise LimitError(f"baking {frames} frames ({vertices} vertices) exceeds the limit "
                             f"({self.options.limits.max_vertices} vertices); lower --bake-fps or "
                             "use --no-bake", code="HW-E-LIMIT-FRAMES", where=where)

    def _session(self):
        """Edits in the session layer (variant switches, SkelBindingAPI), undone when the outermost
        such block ends."""
        return _SessionEdit(self)

    # -- transforms and their animation -------------------------------------------------------
    def _local(self, xformable, time) -> np.ndarray:
        if xformable.GetResetXformStack():
            world = _matrix(xformable.ComputeLocalToWorldTransform(time))
            parent = xformable.GetPrim().GetParent()
            if parent and parent.IsA(UsdGeom.Xformable):
                pw = _matrix(UsdGeom.Xformable(parent).ComputeLocalToWorldTransform(time))
                return np.linalg.solve(pw, world)
            return world
        return _matrix(xformable.GetLocalTransformation(time))

    def _transform(self, prim):
        """Rest matrix and translation/rotation/scale tracks of an Xformable (spec 4.2, 7.1, 7.4-7.7)."""
        xf = UsdGeom.Xformable(prim)
        rest = self._local(xf, self.rest_time)
        if not np.all(np.isfinite(rest)):
            self.diag.warn("HW-W-USD-XFORM", "non-finite transform replaced by identity",
                           str(prim.GetPath()))
            return np.eye(4), []
        if not xf.TransformMightBeTimeVarying():
            return rest, []
        samples = set()
        for op in xf.GetOrderedXformOps():
            samples.update(op.GetTimeSamples())
        if len(samples) < 2:
            return rest, []
        lo, hi = min(samples), max(samples)
        grid = set(samples)
        if hi - lo <= MAX_SAMPLES:
            grid.update(float(t) for t in range(math.ceil(lo), math.floor(hi) + 1))
        times = np.array(sorted(grid), dtype=np.float64)
        if len(times) > MAX_SAMPLES:
            times = np.linspace(lo, hi, MAX_SAMPLES)
        mats = [self._local(xf, Usd.TimeCode(float(t))) for t in times]
        if not np.all(np.isfinite(mats)):
            self.diag.warn("HW-W-USD-XFORM", "animated transform has non-finite samples; "
                           "imported without its animation", str(prim.GetPath()))
            return rest, []
        tracks = matrix_tracks(times, np.array(mats))
        self.tracks.extend(tracks)
        return rest, tracks

    def _retime(self) -> float | None:
        """Track times from time codes to seconds from the start; the clip length."""
        tcps = self.meta["tcps"]
        start, end = self.meta["start"], self.meta["end"]
        self.tracks.extend(self.geometry.tracks)
        if not self.tracks and not self.baked:
            return None
        firsts = [float(t.times[0]) for t in self.tracks] + [float(b.times[0]) for b in self.baked]
        t0 = start if start is not None else min(firsts)
        with np.errstate(over="ignore", invalid="ignore"):  # time codes near 1e308: checked below
            for b in self.baked:
                b.times = (np.asarray(b.times, dtype=np.float64) - t0) / tcps
            for t in self.tracks:  # samples before the start keep shaping the curve; none is played
                t.times = (np.asarray(t.times, dtype=np.float64) - t0) / tcps
        if not all(np.isfinite(x.times).all() for x in [*self.baked, *self.tracks]):
            raise FormatError("time samples span more seconds than a float64 holds",
                              code="HW-E-USD-TIME")
        for node, prim, guess in self.switches:   # TLoops counted from that same time 0
            if guess != t0:
                node.switch = switch_cycle(prim, t0, tcps) or node.switch
        if start is not None and end is not None and end > start:
            return (end - start) / tcps
        return None


def _prune(roots: list, containers: set[int]) -> list:
    """Drop container nodes left empty (e.g. a Scope that only holds Materials).

    A prim without children stays even when empty: an Xform can be a locator.
    """
    def empty(n) -> bool:
        return (id(n) in containers and not n.children and n.mesh is None and n.light is None
                and n.camera is None and n.baked is None and not n.lod_levels and not n.tracks)

    order, stack = [], [(None, r) for r in roots]
    while stack:  # parents before children; pruned below in reverse (children first)
        parent, node = stack.pop()
        order.append((parent, node))
        stack.extend((node, c) for c in node.children)
    for parent, node in reversed(order):
        if parent is not None and empty(node):
            parent.children.remove(node)
    return [r for r in roots if not empty(r)]


class _SessionEdit:
    """Edits go to the session layer; the outermost block clears it (and what was read under it)."""

    def __init__(self, reader: _UsdReader):
        self.reader = reader

    def __enter__(self):
        stage = self.reader.stage
        self.context = Usd.EditContext(stage, stage.GetSessionLayer())
        self.context.__enter__()
        self.reader.sessions += 1
        return self

    def __exit__(self, *exc):
        self.context.__exit__(*exc)
        self.reader.sessions -= 1
        if not self.reader.sessions:
            self.reader.stage.GetSessionLayer().Clear()
            self.reader.skel_targets.clear()
        return False


def read(path: Path, options, diag: Diagnostics, guard=None):
    """Read a USD stage into a HoloWeb Scene (one-line FormatError on malformed input).

    `guard`: the path's `usd_stage.CrateGuard` if the caller started it before importing this
    module (the registry's entry `usd_stage.read` does); else one runs here.
    """
    path = Path(path)
    if guard is None:
        with CrateGuard(path, options.limits) as own:
            return read(path, options, diag, own)
    try:
        with guard.reading():  # as the guard's child read it
            stage = open_stage(path, options, diag, guard)
            # the walk reads values lazily: the crate reader's chatter on fd 2 becomes a warning
            with pxr_diagnostics(diag), quiet_stderr(diag, only=CRATE_CHATTER):
                reader = _UsdReader(stage, path, options, diag)
                source = reader.build()
    except HwError:
        raise
    except UnicodeDecodeError:  # pxr hands back a corrupt name or string as undecodable bytes
        raise FormatError("USD: a name or string in the file is not valid UTF-8",
                          code="HW-E-USD") from None
    except Exception as exc:  # pxr raises Tf errors (RuntimeError) from deep inside traversal
        if isinstance(exc, Tf.ErrorException):
            raise ensure_hw_error(exc) from None
        raise
    scene = build_scene(source, options, diag)
    if reader.wrapped:
        shared = share_prototypes(scene)
        if shared:
            diag.info("HW-I-USD-SHARED-PROTOTYPES", f"prototypes holding animation, baked frames, LOD or "
                      f"nested instances drawn by {shared} Instances of one Prototype each")
    collapse_instance_groups(scene)
    return scene
