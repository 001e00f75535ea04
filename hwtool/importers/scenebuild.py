"""Format-independent scene building: a `SourceScene` in, a HoloWeb `Scene` out.

Every importer (glTF, OBJ, USD) describes its file with the dataclasses of
`scenebuild_source` and calls `build_scene`; the mapping rules of issue 4
live here once (documented in docs/import-mapping.md):

- Units and axes (spec 4.1): every local matrix is conjugated by the source
  -> vworld conversion C (uniform scale ``100 * meters_per_unit``, and a -90
  degree turn about X for Z-up sources), geometry is multiplied by C, so the
  hierarchy stays one-to-one with the source, in centimetres, +Y up, under one
  HRoot at the origin.
- Transforms (spec 4.2): `split_matrix` factors a matrix into a gen_ori
  (translation, rotation, uniform scale) and a residual 3x3 (non-uniform or
  negative scale, shear).  A residual is baked into the geometry below the
  node (normals by the inverse transpose, winding flipped when it mirrors) and
  pushed into the children's matrices, with a HW-W-NONUNIFORM-SCALE /
  HW-W-NEGATIVE-SCALE / HW-W-SHEAR warning naming the node.
- Reuse (spec 9.1): a mesh drawn by several nodes (with the same baked
  residual) becomes one Prototype and an Instance per use.
- Animation (spec 7.1-7.7): node tracks are resampled by `scenebuild_tracks`
  to linear segments and become a PRPath/PPath/RPath and a Scaler, each the
  first child of its own group (an outer group for translation+rotation, an
  inner one for scale) with ELE_ANI_PRESENT|ELE_ANI_XFORM; color/opacity
  tracks become Colorer/Opacator groups (ELE_ANI_ATTR).  Key time t maps to
  alpha t / clip_length, forward_time = clip length, looped forward waveform
  (one-shot forward with ``options.loop = False``).
- Baked deformation (spec 7.10): `BakedFrames` become a TLoop group with one
  child group per frame; frames used by several nodes (one object) are one
  Prototype holding that group, drawn by an Instance per node, like a mesh.
- Lights, sky, fog (spec 8.3-8.8): at most eight Light aspects, numbered in
  order, a Sky with the background color and a Fog, all under an
  EnvironmentProximitySphere (first child of an "environment" group) whose
  radius encloses the scene.
- Cameras (spec 8.1-8.2): a TeleportTarget per camera; the first camera also
  gets an AvatarSoul.
- LOD (spec 7.13): `SourceNode.lod_levels` become an LOD group, children
  coarsest first, switch distances from the screen coverages.

The HoloWeb node construction is in `scenebuild_nodes`; the track resampling
in `scenebuild_tracks`; the matrix math in `scenebuild_transforms`.

API (what importers use):

- `build_scene(source: SourceScene, options, diag) -> Scene` -- the whole mapping.
- The `Source*` dataclasses, `BakedFrames` and `Track` (re-exported here).
- Building blocks: `conversion_matrix(meters_per_unit, up_axis)`,
  `split_matrix(m4) -> SplitTransform` (and `split_linear_parts` for (K, 3, 3)
  stacks), `bake_linear(prim, m3)`, `trs_matrices(t, q, s)`,
  `matrix_to_trs(m4)`, `rotation_to_quat(r3)` / `rotations_to_quats(rK33)`;
  from `scenebuild_tracks`: `evaluate(track, times)`, `dense_times(tracks, t0, t1)`,
  `linearize(times, values, tolerance, rotation=, relative=)`, `slerp`,
  `align_quaternions`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import FormatError, LimitError
from ..options import ConvertOptions
from . import scenebuild_nodes as hw
from .scenebuild_source import (BakedFrames, SourceCamera, SourceLight, SourceMaterial,  # noqa: F401
                                SourceMesh, SourceNode, SourcePrimitive, SourceScene,
                                SourceTexture)
from .scenebuild_tracks import Track, align_quaternions, dense_times, evaluate, linearize  # noqa: F401
from .scenebuild_transforms import (_EYE3, SplitTransform, bake_linear, conversion_matrix,  # noqa: F401
                                    matrix_to_trs, rotation_to_quat, rotations_to_quats, span_length,
                                    split_linear_parts, split_matrix, trs_matrices)

MAX_LIGHTS = 8             # spec 8.4: lights 0..7
POSITION_TOLERANCE = 2e-4  # animation: fraction of the scene's bounding-box diagonal
ROTATION_TOLERANCE = 0.1   # animation: degrees
TEXCOORD_BITS = 12         # texture coordinate precision per repeat: 1/4096
MAX_TEXCOORD_SCALE = 2.0 ** 15  # Texture scale_s/scale_t: past this, texture coordinates are clamped


# --------------------------------------------------------------------------- the build

def build_scene(source: SourceScene, options: ConvertOptions | None = None,
                diag: Diagnostics | None = None):
    """Map a `SourceScene` to a HoloWeb `Scene` by the rules in the module docstring.

    The HRoot's children are, in order: Texture and Material nodes (indices
    1.., referenced by Geoms), Prototypes of reused meshes, then the content:
    the source's root nodes as Groups -- inside an "environment" Group whose
    first child is an EnvironmentProximitySphere when the scene has lights,
    a background or fog.
    """
    builder = _Builder(source, options or ConvertOptions(), diag if diag is not None else Diagnostics())
    return builder.build()


class _Slot:
    """Placeholder for a mesh use in a children list, filled once reuse is known."""


@dataclasses.dataclass
class _Frame:
    """Traversal state for one source node."""

    node: SourceNode
    out: list              # the children list the node's HoloWeb nodes go into
    residual: np.ndarray   # 3x3 pushed down from the ancestors (in vworld axes)
    world_scale: float     # uniform scale of the parent's frame in vworld cm per unit
    where: str


class _Builder:
    def __init__(self, source: SourceScene, options: ConvertOptions, diag: Diagnostics):
        self.src = source
        self.options = options
        self.diag = diag
        self.unit_cm = 100.0 * float(source.meters_per_unit)
        if not (math.isfinite(self.unit_cm) and self.unit_cm > 0):
            raise FormatError(f"a unit of {source.meters_per_unit!r} metres is not a usable length scale",
                              code="HW-E-UNITS")
        self.conv = conversion_matrix(source.meters_per_unit, source.up_axis)
        self.conv_inv = np.linalg.inv(self.conv)
        self.conv_rot = self.conv[:3, :3] / self.unit_cm
        self.clip_length = source.clip_length if source.clip_length else _longest_track(source)
        # (children list, its placeholder, SourceMesh or BakedFrames, residual, where, node name)
        self.mesh_uses: list[tuple[list, _Slot, SourceMesh | BakedFrames, np.ndarray, str, str]] = []
        self.lights: list[tuple[list, SourceLight, float, str]] = []
        self.cameras: list[tuple[list, SourceCamera, str]] = []
        self.bounds = (np.full(3, -1.0), np.full(3, 1.0))
        self.diagonal = 1.0
        self.mat_index: list[int] = []
        self.tex_index: list[int] = []
        self.dropped_extras = 0
        self.colors_dropped: set[str] = set()
        self.uv_clamped: set[str] = set()
        self.tex_scale: list[tuple[float, float]] = []

    # -- entry
    def build(self):
        self.diagonal = max(self._estimate_bounds(), 1e-9)
        self.tex_scale = self._texcoord_scales()
        appearance, self.mat_index, self.tex_index = hw.materials_and_textures(
            self.src.materials, self.src.textures, self.diag, self.tex_scale)
        content: list = []
        self._walk([_Frame(n, content, np.eye(3), 1.0, n.path or f"/{n.name or i}")
                    for i, n in reversed(list(enumerate(self.src.roots)))])
        prototypes = self._place_meshes()
        self._place_lights()
        self._place_cameras()
        content = self._environment(content)
        self._report_extras()
        scene = hw.scene(self.src.name, [*appearance, *prototypes, *content])
        _check_depth(scene, self.options.limits.max_depth)
        return scene

    def _estimate_bounds(self) -> float:
        """Bounding box of the rest-pose scene in vworld units; returns its diagonal."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        # overflowing matrices are refused per node later (_local); here they just
        # drop out of the estimate without numpy warnings on stderr
        with np.errstate(over="ignore", invalid="ignore"):
            stack = [(n, self.conv) for n in self.src.roots]
            while stack:
                node, parent = stack.pop()
                world = parent @ np.asarray(node.matrix, dtype=np.float64)
                meshes = [node.mesh] if node.mesh is not None else []
                if node.baked is not None and node.baked.frames:
                    meshes.append(node.baked.frames[0])
                placements = [world @ np.asarray(m, dtype=np.float64) for m in node.instances] or [world]
                for mesh in meshes:
                    for prim in mesh.primitives:
                        p = np.asarray(prim.positions, dtype=np.float64)
                        if not len(p):
                            continue
                        corners = np.array(np.meshgrid(*np.array([p.min(0), p.max(0)]).T)).reshape(3, -1).T
                        for place in placements:
                            wp = corners @ place[:3, :3].T + place[:3, 3]
                            lo, hi = np.minimum(lo, wp.min(0)), np.maximum(hi, wp.max(0))
                if not meshes:
                    lo, hi = np.minimum(lo, world[:3, 3]), np.maximum(hi, world[:3, 3])
                stack.extend((c, world) for c in node.children + node.lod_levels)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            return 100.0
        self.bounds = (lo, hi)
        diagonal = span_length(lo, hi)
        return diagonal if diagonal < np.inf else 100.0

    def _report_extras(self) -> None:
        if self.dropped_extras:
            self.diag.warn("HW-W-EXTRAS-DROPPED",
                           f"extras of {self.dropped_extras} source object(s) dropped: the HoloWeb "
                           f"object model has no component for application data")

    # -- hierarchy
    def _walk(self, stack: list[_Frame]) -> None:
        count = 0
        while stack:
            frame = stack.pop()
            count += 1
            if count > self.options.limits.max_nodes:
                raise LimitError(f"more than {self.options.limits.max_nodes} nodes",
                                 code="HW-E-LIMIT-NODES", where=frame.where)
            if frame.node.lod_levels:
                self._lod(frame, stack)
            else:
                self._node(frame, stack)

    def _node(self, frame: _Frame, stack: list[_Frame]) -> None:
        node = frame.node
        if node.extras:
            self.dropped_extras += 1
        xform_tracks = [t for t in node.tracks if t.path in ("translation", "rotation", "scale")]
        matrix = np.asarray(node.matrix, dtype=np.float64)
        if xform_tracks and self.clip_length <= 0:  # a clip of one instant: its pose, held
            matrix = _posed(matrix, xform_tracks, 0.0)
            xform_tracks = []
        split = split_matrix(self._local(matrix, frame.residual, frame.where))
        if xform_tracks:
            group, inner = self._animated_group(node, xform_tracks, frame, split)
        else:
            group = hw.group(node.name, hw.gen_ori(split.translation, split.rotation, split.scale))
            inner = group
        self._warn_residual(split, matrix, frame.residual, node, frame.where)
        residual = split.residual if split.has_residual else np.eye(3)
        frame.out.append(group)
        world_scale = frame.world_scale * split.scale
        if node.baked is not None:
            self._use_mesh(inner.children, node.baked, residual, frame.where, node.name)
        elif node.mesh is not None and node.instances:
            self._instances(node, inner.children, residual, frame.where)
        elif node.mesh is not None:
            self._use_mesh(inner.children, node.mesh, residual, frame.where)
        if node.light is not None:
            self.lights.append((inner.children, node.light, world_scale, frame.where))
        if node.camera is not None:
            self.cameras.append((inner.children, node.camera, frame.where))
        kids = inner.children if node.switch is None else self._switch(node, inner).children
        for i, child in reversed(list(enumerate(node.children))):
            stack.append(_Frame(child, kids, residual, world_scale,
                                child.path or f"{frame.where}/{child.name or i}"))

    def _switch(self, node: SourceNode, inner):
        """The group whose first child is a TLoop showing the node's children one at a time (spec
        7.10): the node's own, or a ``<node>#switch`` group in it when something else is there."""
        holder = inner
        if inner.children or node.mesh is not None or node.baked is not None or node.light or node.camera:
            holder = hw.group(f"{node.name}#switch", hw.IDENTITY)
            inner.children.append(holder)
        cycle, looping = node.switch
        hw.attach_operator(holder, hw.tloop(_op_name(node.name, "tloop"), cycle, looping), xform=False,
                           attribute=False)
        return holder

    def _local(self, matrix, residual: np.ndarray, where: str) -> np.ndarray:
        """A source matrix in centimetres and +Y up, with the parent's baked residual applied;
        one that overflows (a scale near 1e308 times the unit) is refused at the node."""
        with np.errstate(over="ignore", invalid="ignore"):
            local = self.conv @ np.asarray(matrix, dtype=np.float64) @ self.conv_inv
            local[:3, :] = residual @ local[:3, :]
        if not np.isfinite(local).all():
            raise FormatError("the node's transform overflows (not finite in centimetres)",
                              code="HW-E-TRANSFORM-RANGE", where=where)
        return local

    def _instances(self, node: SourceNode, out: list, residual: np.ndarray, where: str) -> None:
        """One placed use of the node's mesh per instance matrix (EXT_mesh_gpu_instancing)."""
        for k, extra in enumerate(node.instances):
            s = split_matrix(self._local(extra, residual, f"{where} instance {k}"))
            self._warn_residual(s, extra, residual, node, f"{where} instance {k}")
            holder = hw.group(f"{node.name}#{k}", hw.gen_ori(s.translation, s.rotation, s.scale))
            out.append(holder)
            self._use_mesh(holder.children, node.mesh, s.residual if s.has_residual else np.eye(3), where)

    def _warn_residual(self, split: SplitTransform, matrix, inherited: np.ndarray, node: SourceNode,
                       where: str) -> None:
        """Warn about what of `split`'s residual the node's own `matrix` holds: below a node
        already named, the residual `inherited` from it is only carried down to the geometry."""
        if not split.has_residual:
            return
        if float(np.abs(inherited - _EYE3).max()) > 0:
            split = split_matrix(self._local(matrix, _EYE3, where))
            if not split.has_residual:
                return
        label = node.name or where
        for kind in split.residual_kinds():
            code, what = {"negative": ("HW-W-NEGATIVE-SCALE", "negative (mirroring) scale"),
                          "nonuniform": ("HW-W-NONUNIFORM-SCALE", "non-uniform scale"),
                          "shear": ("HW-W-SHEAR", "shear")}[kind]
            if node.mesh is not None or node.baked is not None or node.children:
                self.diag.warn(code, f"baked {what} of node '{label}' into its geometry", where)
            else:
                self.diag.warn(code, f"dropped {what} of node '{label}': no geometry below it", where)

    # -- transform animation
    def _animated_group(self, node: SourceNode, tracks: list[Track], frame: _Frame,
                        rest: SplitTransform):
        """Groups with PRPath/PPath/RPath and Scaler operators for a TRS-animated node.

        The outer group (named as the node) holds the base translation, rotation
        and scale of the first sample and a path whose values are *relative*
        to them (first point: zero offset, identity rotation), so it means the
        same whether a browser reads PPath/RPath values as offsets from the
        first point or from the group's transform (spec 7.4-7.6).  An inner
        group ``<name>#scale`` carries a Scaler relative to the first scale.
        """
        rest_t, rest_q, rest_s = matrix_to_trs(np.asarray(node.matrix, dtype=np.float64))
        times = dense_times(tracks, 0.0, self.clip_length)
        k = len(times)
        parts = {"translation": np.repeat(rest_t[None], k, 0), "rotation": np.repeat(rest_q[None], k, 0),
                 "scale": np.repeat(rest_s[None], k, 0)}
        for tr in tracks:
            parts[tr.path] = evaluate(tr, times)
        mats = self.conv[None] @ trs_matrices(parts["translation"], parts["rotation"], parts["scale"]) \
            @ self.conv_inv[None]
        mats[:, :3, :] = frame.residual[None] @ mats[:, :3, :]
        residual = rest.residual if rest.has_residual else np.eye(3)
        trans = mats[:, :3, 3].copy()
        rots, scales, residuals = split_linear_parts(mats[:, :3, :3] @ np.linalg.inv(residual)[None])
        worst = float(np.abs(residuals - np.eye(3)[None]).max())
        label = node.name or frame.where
        if worst > 1e-4:
            self.diag.warn("HW-W-ANIMATED-NONUNIFORM-SCALE",
                           f"animated non-uniform scale of node '{label}' approximated by a uniform "
                           f"scale (largest residual {worst:.3g})", frame.where)
        quats = align_quaternions(rotations_to_quats(rots))
        moving_t = np.ptp(trans, axis=0).max() > 1e-9 * self.diagonal
        moving_r = np.degrees(2 * np.arccos(np.clip(np.abs(quats @ quats[0]), 0, 1))).max() > 1e-6
        moving_s = np.ptp(scales) > 1e-9 * np.abs(scales).max()
        if not (moving_t or moving_r or moving_s):
            static = hw.group(node.name, hw.gen_ori(trans[0], rots[0], scales[0]))
            return static, static
        # the group's frame: the first sample's, at a scale it can be divided by (a node that
        # grows from scale 0 is common); the Scaler then carries scale / reference
        reference = scales[0] if abs(scales[0]) > 1e-12 * np.abs(scales).max() else \
            scales[np.argmax(np.abs(scales))]
        if reference == 0:
            reference = 1.0
        moving_s = moving_s or reference != scales[0]
        group = hw.group(node.name, hw.gen_ori(trans[0], rots[0], reference))
        alphas = times / self.clip_length
        if moving_t or moving_r:
            r0_inv = rots[0].T
            offsets = (trans - trans[0]) @ r0_inv.T / reference          # in the group's frame
            rel_q = align_quaternions(rotations_to_quats(r0_inv[None] @ rots))
            tol = POSITION_TOLERANCE * self.diagonal / max(frame.world_scale * abs(reference), 1e-300)
            kind = "prpath" if moving_t and moving_r else "ppath" if moving_t else "rpath"
            keep = {0, k - 1}
            if moving_t:
                keep |= _kept(alphas, linearize(alphas, offsets, tol)[0])
            if moving_r:
                keep |= _kept(alphas, linearize(alphas, rel_q, ROTATION_TOLERANCE, rotation=True)[0])
            idx = np.array(sorted(keep))
            values = [offsets[idx]] if moving_t else []
            if moving_r:
                values.append(rel_q[idx])
            path = hw.operator(kind, alphas[idx], np.concatenate(values, axis=1), self.clip_length,
                               self.options.loop, name=_op_name(node.name, kind))
            hw.attach_operator(group, path, xform=True)
        inner = group
        if moving_s:
            kept_a, kept_s = linearize(alphas, (scales / reference)[:, None], 1e-4, relative=True)
            scaler = hw.operator("scaler", kept_a, kept_s, self.clip_length, self.options.loop,
                                 name=_op_name(node.name, "scaler"))
            if moving_t or moving_r:
                inner = hw.group(f"{node.name}#scale", hw.IDENTITY)
                group.children.append(inner)
                hw.attach_operator(inner, scaler, xform=True)
            else:
                hw.attach_operator(group, scaler, xform=True)
        return group, inner

    def _attribute_groups(self, prim: SourcePrimitive, label: str) -> list:
        """Colorer/Opacator groups for a primitive's color/opacity tracks, outermost first."""
        groups = []
        for tr in prim.tracks:
            if tr.path not in ("color", "opacity") or self.clip_length <= 0:
                continue
            times = dense_times([tr], 0.0, self.clip_length)
            values = evaluate(tr, times)[:, :3 if tr.path == "color" else 1]
            kept_a, kept_v = linearize(times / self.clip_length, values, 1.0 / 512)
            kind = "colorer" if tr.path == "color" else "opacator"
            g = hw.group(f"{label}#{tr.path}", hw.IDENTITY)
            hw.attach_operator(g, hw.operator(kind, kept_a, kept_v, self.clip_length, self.options.loop,
                                              name=_op_name(label, kind)), xform=False)
            groups.append(g)
        return groups

    # -- meshes
    def _use_mesh(self, out: list, mesh: SourceMesh | BakedFrames, residual: np.ndarray, where: str,
                  node_name: str = "") -> None:
        """A use of a mesh (or of baked frames, named after the node), placed by `_place_meshes`."""
        slot = _Slot()
        out.append(slot)
        self.mesh_uses.append((out, slot, mesh, residual, where, node_name))

    def _place_meshes(self) -> list:
        """Geoms for meshes (frame groups for baked frames) used once; one Prototype + an
        Instance per use for reused ones (spec 9.1; a TLoop, a function of vworld time only,
        shows the same frame in every instance)."""
        by_key: dict[tuple, list] = {}
        for use in self.mesh_uses:
            by_key.setdefault((id(use[2]), np.round(use[3], 9).tobytes()), []).append(use)
        fills: dict[int, list] = {}
        prototypes = []
        lo, hi = self.bounds
        center, radius = 0.5 * lo + 0.5 * hi, max(span_length(lo, hi), 1.0) * 2.0
        for uses in by_key.values():
            _, slot, mesh, residual, where, node_name = uses[0]
            if (mesh.frames[0] if isinstance(mesh, BakedFrames) else mesh).extras:
                self.dropped_extras += 1
            if isinstance(mesh, BakedFrames):
                name = f"{node_name}#frames"
                nodes = [self._baked(node_name, mesh, residual, where, prototypes, (center, radius))]
            else:
                name, nodes = mesh.name, self._mesh_nodes(mesh, residual, where)
            if len(uses) == 1:
                fills[id(slot)] = nodes
                continue
            proto = hw.prototype(name, nodes, center, radius)
            prototypes.append(proto)
            for use in uses:
                fills[id(use[1])] = [hw.instance(name, proto)]
        for out, *_ in self.mesh_uses:
            out[:] = [m for n in out for m in (fills.get(id(n), []) if isinstance(n, _Slot) else [n])]
        return prototypes

    def _mesh_nodes(self, mesh: SourceMesh, residual: np.ndarray, where: str,
                    walk: SourceMesh | None = None) -> list:
        """One Geom per primitive (in Colorer/Opacator groups when its color is animated).

        `walk`: a baked animation's first frame, whose positions order every frame's
        generalized mesh, so the frames share one mesh built once (`encode_mesh`)."""
        linear = residual @ self.conv[:3, :3]
        nodes = []
        for i, prim in enumerate(mesh.primitives):
            setup = self._primitive_setup(mesh, i, prim, where)
            if setup is None:
                continue
            fitted, name, mat_index, tex_index, texcoord_bits = setup
            walk_positions = None
            if walk is not None and i < len(walk.primitives) \
                    and np.shape(walk.primitives[i].positions) == np.shape(prim.positions):
                walk_positions = walk.primitives[i].positions
            node = hw.geom(bake_linear(fitted, linear), name, self.src.materials, self.options,
                           mat_index, tex_index, texcoord_bits, walk_positions=walk_positions)
            nodes.append(self._in_attribute_groups(prim, name, node))
        return nodes

    def _frame_nodes(self, frames: list[SourceMesh], residual: np.ndarray, where: str) -> list[list]:
        """`_mesh_nodes` of every frame of a baked animation (per frame, its node list).

        Frames that differ only in positions and normals (a posed mesh: the same
        primitives, materials, texture coordinates and colors) are set up once and
        encoded together (`encode_frames`: one generalized mesh, ordered by the first
        frame, and one color or texture coordinate stream for all); the Geoms are the
        ones `_mesh_nodes` makes frame by frame."""
        first = frames[0]
        if not all(_posed_alike(first, mesh) for mesh in frames[1:]):
            return [self._mesh_nodes(mesh, residual, where, walk=first) for mesh in frames]
        linear = residual @ self.conv[:3, :3]
        per_frame: list[list] = [[] for _ in frames]
        for i, prim in enumerate(first.primitives):
            setup = self._primitive_setup(first, i, prim, where)
            if setup is None:
                continue
            fitted, name, mat_index, tex_index, texcoord_bits = setup
            posed = [bake_linear(dataclasses.replace(fitted, positions=mesh.primitives[i].positions,
                                                     normals=mesh.primitives[i].normals), linear)
                     for mesh in frames]
            geoms = hw.geoms(posed, name, self.src.materials, self.options, mat_index, tex_index,
                             texcoord_bits, walk_positions=prim.positions)
            for nodes, mesh, node in zip(per_frame, frames, geoms):
                nodes.append(self._in_attribute_groups(mesh.primitives[i], name, node))
        return per_frame

    def _primitive_setup(self, mesh: SourceMesh, i: int, prim: SourcePrimitive, where: str):
        """(primitive with stream texture coordinates, Geom name, material index, texture
        index, texture coordinate bits) of a mesh's primitive; None (warned) when it draws
        nothing."""
        if prim.primitive_count() == 0:
            self.diag.warn("HW-W-EMPTY-PRIMITIVE",
                           f"primitive {i} of mesh '{mesh.name}' draws nothing; dropped", where)
            return None
        name = prim.name or (mesh.name if len(mesh.primitives) == 1 else f"{mesh.name}#{i}")
        mat = prim.material if prim.material is not None and prim.material < len(self.mat_index) else None
        mat_index = self.mat_index[mat] if mat is not None else 0
        tex = self.src.materials[mat].texture if mat is not None else None
        tex_index = self.tex_index[tex] if tex is not None and tex < len(self.tex_index) else 0
        if tex_index and prim.texcoords is not None and prim.colors is not None \
                and mesh.name not in self.colors_dropped:
            self.colors_dropped.add(mesh.name)
            self.diag.warn("HW-W-VERTEX-COLORS-DROPPED",
                           f"vertex colors of mesh '{mesh.name}' dropped: a HoloWeb stream carries "
                           f"colors or texture coordinates, and it is textured", where)
        if tex_index and prim.texcoords is not None:
            prim = self._fit_texcoords(prim, tex, mesh.name, where)
        return prim, name, mat_index, tex_index, self._texcoord_bits(tex if tex_index else None)

    def _in_attribute_groups(self, prim: SourcePrimitive, name: str, node):
        """`node` inside the primitive's Colorer/Opacator groups, outermost returned."""
        for g in reversed(self._attribute_groups(prim, name)):
            g.children.append(node)
            node = g
        return node

    def _texcoord_scales(self) -> list[tuple[float, float]]:
        """Per source texture, the (s, t) scale of its Texture: the largest that any primitive
        drawn with it needs (`_stream_texcoords`).  The stream holds the coordinates divided
        by it and the Texture multiplies them back (spec 9.1, 13's texture matrix)."""
        need = np.ones((len(self.src.textures), 2))
        seen, stack = set(), list(self.src.roots)
        while stack and len(seen) <= self.options.limits.max_nodes:  # the walk reports the limit
            node = stack.pop()
            if id(node) in seen:
                continue
            seen.add(id(node))
            stack += [*node.children, *node.lod_levels]
            meshes = [node.mesh] if node.mesh is not None else []
            meshes += node.baked.frames if node.baked is not None else []
            for prim in (p for m in meshes for p in m.primitives if p.texcoords is not None):
                tex = self._source_texture(prim)
                if tex is not None and len(prim.texcoords):
                    need[tex] = np.maximum(need[tex], _stream_texcoords(prim.texcoords,
                                                                        self.src.textures[tex])[1])
        return [(float(s), float(t)) for s, t in need]

    def _source_texture(self, prim: SourcePrimitive) -> int | None:
        """The index into SourceScene.textures of the texture `prim` is drawn with, if any."""
        mat = prim.material if prim.material is not None and prim.material < len(self.src.materials) else None
        tex = self.src.materials[mat].texture if mat is not None else None
        return tex if tex is not None and 0 <= tex < len(self.src.textures) else None

    def _texcoord_bits(self, tex: int | None) -> int:
        """Stream bits per unit that keep TEXCOORD_BITS per repeat under the texture's scale."""
        if tex is None:
            return TEXCOORD_BITS
        return int(min(15, TEXCOORD_BITS + math.log2(max(self.tex_scale[tex]))))

    def _fit_texcoords(self, prim: SourcePrimitive, tex: int, mesh_name: str,
                       where: str) -> SourcePrimitive:
        """Texture coordinates for the stream: `_stream_texcoords` divided by the texture's
        scale.  Non-finite values (set to 0) and what still does not fit (clamped) are
        warned about."""
        uv, _ = _stream_texcoords(prim.texcoords, self.src.textures[tex])
        uv /= np.asarray(self.tex_scale[tex])
        finite = np.isfinite(uv)
        if (not finite.all() or uv[finite].min(initial=0.0) < -1.0 or uv[finite].max(initial=0.0) >= 1.0) \
                and mesh_name not in self.uv_clamped:
            self.uv_clamped.add(mesh_name)
            self.diag.warn("HW-W-TEXCOORD-RANGE", f"texture coordinates of mesh '{mesh_name}' are not finite "
                           f"or span more than {MAX_TEXCOORD_SCALE:g} repeats; clamped", where)
        uv = np.clip(np.where(finite, uv, 0.0), -1.0, 1.0)
        return dataclasses.replace(prim, texcoords=uv)

    def _baked(self, node_name: str, baked: BakedFrames, residual: np.ndarray, where: str,
               prototypes: list, sphere: tuple):
        """A TLoop group with one child group per baked frame (spec 7.10).  The TLoop shows
        its frames for equal times, so a held pose (weights constant for a while) spans
        several frames: such a run of equal frames draws one Prototype, an Instance in each
        (spec 9.1), appended to `prototypes`; `sphere` is their (centre, radius)."""
        length = self.clip_length if self.clip_length > 0 else 1.0
        group = hw.group(f"{node_name}#frames", hw.IDENTITY)
        per_frame = self._frame_nodes(baked.frames, residual, where)
        i = 0
        while i < len(per_frame):
            end = i + 1
            while end < len(per_frame) and _same_geoms(per_frame[end], per_frame[i]):
                end += 1
            contents = [per_frame[i]]
            if end - i > 1:
                proto = hw.prototype(f"{node_name}#frame{i}", per_frame[i], *sphere)
                prototypes.append(proto)
                contents = [[hw.instance(proto.name, proto)] for _ in range(i, end)]
            for k, nodes in enumerate(contents, start=i):
                group.children.append(hw.group(f"{node_name}#frame{k}", hw.IDENTITY,
                                               None, nodes))
            i = end
        if len(baked.frames) > 1:
            hw.attach_operator(group, hw.tloop(_op_name(node_name, "tloop"), length, self.options.loop),
                               xform=False, attribute=False)
        return group

    def _lod(self, frame: _Frame, stack: list[_Frame]) -> None:
        """An LOD group (spec 7.13): the node and its coarser levels, coarsest first.

        Level i is shown while the screen coverage of the node's bounding
        sphere exceeds ``lod_coverage[i]`` at a 60 degree field of view:
        ``distance_i = r / (coverage_i * tan(30 deg))``; the last level has no
        far limit when its coverage is 0.  A source that states the distances
        (`SourceNode.lod_distances`: hwtool's own USD export) keeps them.
        """
        node = frame.node
        levels = [dataclasses.replace(node, lod_levels=[], lod_coverage=[]), *node.lod_levels]
        if node.lod_distances:
            distances = list(node.lod_distances)  # the source's own
        else:
            coverage = list(node.lod_coverage[:len(levels)])
            while len(coverage) < len(levels):
                coverage.append(coverage[-1] / 2 if coverage else 0.5)
            radius = self._node_radius(node) * frame.world_scale
            far = [radius / (c * math.tan(math.radians(30.0))) if c > 0 else 1e30 for c in coverage]
            far = list(np.maximum.accumulate(far))  # coarser levels reach at least as far
            distances = [far[-1], *far[-2::-1]]  # one per level (spec 7.13, model lod_child)
        group = hw.group(f"{node.name}#lod", hw.IDENTITY)
        hw.attach_operator(group, hw.lod(_op_name(node.name, "lod"), distances), xform=False, attribute=False)
        frame.out.append(group)
        # children coarsest first: the stack pops the last pushed first
        for level in levels:
            stack.append(_Frame(level, group.children, frame.residual, frame.world_scale,
                                level.path or f"{frame.where}/{level.name}"))

    def _node_radius(self, node: SourceNode) -> float:
        pts = [np.asarray(p.positions, dtype=np.float64) for p in (node.mesh.primitives if node.mesh else [])
               if len(p.positions)]
        if not pts:
            return 0.5 * self.diagonal
        p = np.concatenate(pts) @ np.asarray(node.matrix, dtype=np.float64)[:3, :3].T
        return 0.5 * span_length(p.min(0), p.max(0)) * self.unit_cm

    # -- lights, cameras, environment
    def _leaf_orientation(self):
        """Leaf transform making a leaf look down -Z of the *source* node frame (see docs)."""
        return hw.gen_ori((0, 0, 0), self.conv_rot, 1.0)

    def _place_lights(self) -> None:
        for i, (out, light, world_scale, where) in enumerate(self.lights):
            if i >= MAX_LIGHTS:
                self.diag.warn("HW-W-TOO-MANY-LIGHTS",
                               f"light '{light.name or where}' dropped: HoloWeb has {MAX_LIGHTS} numbered "
                               f"lights (spec 8.4)", where)
                continue
            node = hw.light(light, i, self.unit_cm, world_scale)
            node.transform = self._leaf_orientation()
            out.append(node)

    def _place_cameras(self) -> None:
        for i, (out, camera, where) in enumerate(self.cameras):
            out.append(hw.teleport_target(camera, self._leaf_orientation()))
            if i == 0:
                out.append(hw.avatar_soul(camera, self._leaf_orientation()))

    def _environment(self, content: list) -> list:
        """Wrap the content in an environment group when there are aspects (spec 8.3-8.8)."""
        aspects = []
        if self.src.background is not None:
            aspects.append(hw.sky(self.src.background))
        if self.src.fog is not None:
            _, near, far = self.src.fog
            aspects.append(hw.fog(near * self.unit_cm, far * self.unit_cm))
        if not aspects and not self.lights:
            return content
        lo, hi = self.bounds
        center = 0.5 * lo + 0.5 * hi
        radius = max(span_length(lo, hi), 100.0)  # the box's circumsphere, doubled
        return [hw.environment(center, radius, aspects, content)]


def _stream_texcoords(texcoords: np.ndarray, texture: SourceTexture) -> tuple[np.ndarray, np.ndarray]:
    """Texture coordinates for the stream before scaling, and the power-of-two scale per
    axis that brings them into its [-1, 1) (spec 12.13.5).  The source's values are kept;
    only an axis that would need more than MAX_TEXCOORD_SCALE is first moved toward 0 as
    the wrap mode allows without changing the picture: a whole-repeat shift centering it
    (repeat), an even shift (mirror), or clamping to [0, 1] (clamp: the edge texel either
    way).  Non-finite values are not measured (the caller replaces them)."""
    uv = np.array(texcoords, dtype=np.float64)
    need = np.ones(2)
    for axis, wrap in enumerate((texture.wrap_s, texture.wrap_t)):
        finite = uv[:, axis][np.isfinite(uv[:, axis])]
        if not len(finite):
            continue
        lo, hi = finite.min(), finite.max()
        scale = _power_of_two_scale(lo, hi)
        if scale is None:
            if wrap == "clamp":
                uv[:, axis] = np.clip(uv[:, axis], 0.0, 1.0)
            elif wrap == "mirror":
                uv[:, axis] -= 2.0 * np.floor((lo + hi) / 4.0 + 0.5)
            else:
                uv[:, axis] -= np.floor((lo + hi) / 2.0 + 0.5)
            finite = uv[:, axis][np.isfinite(uv[:, axis])]
            scale = _power_of_two_scale(finite.min(), finite.max()) or MAX_TEXCOORD_SCALE
        need[axis] = scale
    return uv, need


def _power_of_two_scale(lo: float, hi: float) -> float | None:
    """The smallest power of two s (1 .. MAX_TEXCOORD_SCALE) with [lo, hi] inside [-s, s);
    None when there is none."""
    s = 1.0
    while lo < -s or hi >= s:
        if s >= MAX_TEXCOORD_SCALE:
            return None
        s *= 2.0
    return s


def _posed(matrix: np.ndarray, tracks: list[Track], t: float) -> np.ndarray:
    """`matrix` with the parts that `tracks` animate replaced by their values at time t."""
    parts = dict(zip(("translation", "rotation", "scale"), matrix_to_trs(matrix)))
    for tr in tracks:
        parts[tr.path] = evaluate(tr, np.array([t]))[0]
    return trs_matrices(parts["translation"][None], parts["rotation"][None], parts["scale"][None])[0]


def _posed_alike(first: SourceMesh, mesh: SourceMesh) -> bool:
    """Whether `mesh` is `first` posed differently: the same primitives, materials and
    per-vertex data except positions and normals (same shapes; normals on both or neither)."""
    if len(mesh.primitives) != len(first.primitives) or bool(mesh.extras) != bool(first.extras):
        return False
    for a, b in zip(first.primitives, mesh.primitives):
        if a.material != b.material or np.shape(a.positions) != np.shape(b.positions) \
                or (a.normals is None) != (b.normals is None):
            return False
        for x, y in ((a.triangles, b.triangles), (a.lines, b.lines), (a.points, b.points),
                     (a.texcoords, b.texcoords), (a.colors, b.colors)):
            if x is not y and (x is None or y is None or not np.array_equal(x, y)):
                return False
    return True


def _check_depth(scene, limit: int) -> None:
    """LimitError when the built tree nests deeper than `limit` (`--max-depth`, as the .hwb
    and .hwt readers count it: roots at 0): a source's deep node chain, with the groups the
    mapping adds, would otherwise be written as a file no reader accepts."""
    from ..binary.structure import node_label
    from ..model import children_of
    stack = [(root, 0) for root in scene.roots]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            raise LimitError(f"the scene nests deeper than {limit} levels (at {node_label(node)}; "
                             f"--max-depth)", code="HW-E-LIMIT-DEPTH")
        stack.extend((kid, depth + 1) for kid in children_of(node))


def _same_geoms(nodes: list, others: list) -> bool:
    """Whether two frames' nodes are the same plain Geoms: equal streams, transforms and
    appearance (what a held frame's encode gives; anything else counts as different)."""
    return len(nodes) == len(others) and all(
        a.KIND == b.KIND == "Geom" and a.transform == b.transform
        and dataclasses.astuple(a.geometry) == dataclasses.astuple(b.geometry)
        and (a.name, a.color, a.opacity, a.material_index, a.texture_index, a.flags)
        == (b.name, b.color, b.opacity, b.material_index, b.texture_index, b.flags)
        for a, b in zip(nodes, others))


def _op_name(owner: str, kind: str) -> str:
    """Operators are named after what they animate: ``<node> prpath`` (just the kind when unnamed)."""
    return f"{owner} {kind}" if owner else kind


def _kept(alphas: np.ndarray, kept: np.ndarray) -> set[int]:
    return set(np.searchsorted(alphas, kept).tolist())


def _longest_track(source: SourceScene) -> float:
    longest = 0.0
    stack = list(source.roots)
    while stack:
        node = stack.pop()
        tracks = list(node.tracks)
        if node.mesh is not None:
            tracks += [tr for prim in node.mesh.primitives for tr in prim.tracks]
        for tr in tracks:
            if len(tr.times):
                longest = max(longest, float(np.max(tr.times)))
        if node.baked is not None and len(node.baked.times):
            longest = max(longest, float(node.baked.times[-1]))
        stack.extend(node.children + node.lod_levels)
    return longest
