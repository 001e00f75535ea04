"""glTF animation: one clip's channels to tracks, and skins/morphs posed or baked into frames.

- The clip is `options.animation` (a name, or an index) or the first one; the
  others are listed in a HW-W-GLTF-ANIMATIONS warning.  Its length (the
  largest sampler input time) becomes the operators' forward_time.
- translation / rotation / scale channels become `Track`s of their node
  (resampled later by scenebuild).  KHR_animation_pointer channels on
  ``/nodes/N/{translation,rotation,scale,weights}`` do the same, and
  ``/meshes/M/weights`` animates the weights of every node drawing mesh M that
  has no weights of its own (glTF 2.0 section 3.7.2.2: a node's weights
  override its mesh's); on a material's
  ``baseColorFactor`` they become a color track (and an opacity track from
  alpha for BLEND materials) of every primitive using the material; other
  pointers (lights, cameras, texture transforms) are dropped with a warning.
- Skinned meshes (glTF 2.0 section 3.7.3) are posed by their joints' world
  matrices and so ignore their node's transform; they become a new root node
  with identity matrix.  Morph targets use the node's, else the mesh's,
  default weights.  When the clip moves a skin's joints or a node's weights,
  the mesh is baked at `options.bake_fps` into frames (scenebuild makes a
  TLoop); with ``options.bake = False`` the rest pose is kept with a warning.
  Nodes that morph one mesh the same way (the same weights or weight track, no
  skin) get one posed mesh or one set of frames, which scenebuild draws through
  a Prototype and an Instance per node.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import FormatError, LimitError, UsageError
from ..options import ConvertOptions
from .gltf_accessors import read_accessor, ref
from .gltf_mesh import pose_frames
from .scenebuild_source import BakedFrames, SourceMesh, SourceNode
from .scenebuild_tracks import Track, evaluate

MAX_BAKED_FRAMES = 2000
WIDTH = {"translation": 3, "rotation": 4, "scale": 3}


class Animator:
    def __init__(self, reader, options: ConvertOptions, diag: Diagnostics):
        self.reader = reader
        self.raw = reader.raw
        self.options = options
        self.diag = diag
        self.node_tracks: dict[int, list[Track]] = {}
        self.weight_tracks: dict[int, Track] = {}
        self.mesh_weight_tracks: dict[int, Track] = {}
        self.morphed: dict[tuple, tuple] = {}   # (mesh, weights, track) -> (posed mesh, frames)
        self.material_tracks: dict[int, list[Track]] = {}
        self.clip_name = ""
        self.clip_length = 0.0
        self._select()

    # -- the clip
    def _select(self) -> None:
        clips = self.raw.get("animations") or []
        if not clips:
            return
        wanted = self.options.animation
        index = 0
        if wanted is not None:
            names = [c.get("name") for c in clips]
            if wanted in names:
                index = names.index(wanted)
            elif str(wanted).isdigit() and int(wanted) < len(clips):
                index = int(wanted)
            else:
                raise UsageError(f"--animation {wanted!r} names no clip; the file has: "
                                 + ", ".join(f"{i}:{n or ''}" for i, n in enumerate(names)),
                                 code="HW-E-ANIMATION-UNKNOWN", where="/animations")
        if len(clips) > 1:
            others = [f"{i}:{c.get('name') or ''}" for i, c in enumerate(clips) if i != index]
            self.diag.warn("HW-W-GLTF-ANIMATIONS",
                           f"imported animation {index}:{clips[index].get('name') or ''}; not imported: "
                           f"{', '.join(others)} (choose with --animation)", "/animations")
        clip = clips[index]
        self.clip_name = clip.get("name") or f"animation{index}"
        self._channels(clip, index)

    def _channels(self, clip: dict, index: int) -> None:
        where = f"/animations/{index}"
        samplers = clip.get("samplers") or []
        dropped = set()
        for c, channel in enumerate(clip.get("channels") or []):
            cwhere = f"{where}/channels/{c}"
            sampler = ref(samplers, channel.get("sampler"), "sampler", cwhere + "/sampler")
            target = channel.get("target") or {}
            path, node = target.get("path"), target.get("node")
            if path == "pointer":
                pointer = ((target.get("extensions") or {}).get("KHR_animation_pointer") or {}).get("pointer")
                path, node, material, mesh = _pointer(pointer)
                if mesh is not None:
                    ref(self.raw.get("meshes"), mesh, "mesh", cwhere + "/target")
                    times, values, interp = self._sampler(sampler, where)
                    self.mesh_weight_tracks[mesh] = _weight_track(times, values, interp, cwhere)
                    continue
                if material is not None:
                    self._material_channel(sampler, material, cwhere, where)
                    continue
                if path is None:
                    dropped.add(str(pointer))
                    continue
            if path not in ("translation", "rotation", "scale", "weights"):
                dropped.add(str(path))
                continue
            ref(self.reader.nodes_raw, node, "node", cwhere + "/target/node")
            times, values, interp = self._sampler(sampler, where)
            if path == "weights":
                self.weight_tracks[node] = _weight_track(times, values, interp, cwhere)
                continue
            self.node_tracks.setdefault(node, []).append(
                Track(path, times, _shape(values, len(times), WIDTH[path], interp, cwhere), interp))
        if dropped:
            self.diag.warn("HW-W-GLTF-CHANNEL-DROPPED", "animation channels with no HoloWeb operator "
                           f"dropped: {', '.join(sorted(dropped))}", where)

    def _sampler(self, sampler: dict, where: str):
        interp = sampler.get("interpolation", "LINEAR")
        if interp not in ("STEP", "LINEAR", "CUBICSPLINE"):
            raise FormatError(f"unknown interpolation {interp!r}", code="HW-E-GLTF-ANIMATION", where=where)
        times = read_accessor(self.reader.asset, sampler.get("input"), where=where)[:, 0]
        values = read_accessor(self.reader.asset, sampler.get("output"), where=where)
        if len(times) == 0 or np.any(np.diff(times) < 0):
            raise FormatError("animation input times are empty or decrease", code="HW-E-GLTF-ANIMATION",
                              where=where)
        self.clip_length = max(self.clip_length, float(times[-1]))
        return times, values, interp

    def _material_channel(self, sampler: dict, material: int, where: str, clip_where: str) -> None:
        ref(self.reader.materials, material, "material", where)
        times, values, interp = self._sampler(sampler, clip_where)
        width = values.size // (len(times) * (3 if interp == "CUBICSPLINE" else 1))
        v = _shape(values, len(times), width, interp, where)
        tracks = self.material_tracks.setdefault(material, [])
        tracks.append(Track("color", times, v[..., :3], interp))
        if width == 4 and self.reader.materials[material].alpha_mode == "BLEND":
            tracks.append(Track("opacity", times, v[..., 3:4], interp))

    # -- applying to the source nodes
    def apply(self, src_nodes: dict[int, SourceNode], roots: list[int]) -> list[SourceNode]:
        """Attach tracks; pose or bake skinned and morphed meshes.  Returns new root nodes."""
        for index, tracks in self.node_tracks.items():
            if index in src_nodes:
                src_nodes[index].tracks = tracks
        for mesh, _ in self.reader.meshes.values():
            for i, prim in enumerate(mesh.primitives):
                if prim is not None and prim.material in self.material_tracks:
                    prim.tracks = list(self.material_tracks[prim.material])
        extra_roots = []
        for index, node in src_nodes.items():
            raw = self.reader.nodes_raw[index]
            if raw.get("mesh") is None:
                continue
            mesh, deforms = self.reader.mesh(raw["mesh"])
            skin = raw.get("skin")
            if skin is None and not any(d.morphs for d in deforms):
                continue
            result = self._deformed(index, node, mesh, deforms, skin)
            if skin is not None and result is not None:
                node.mesh = None
                node.baked = None
                extra_roots.append(result)
        return extra_roots

    def _deformed(self, index, node, mesh, deforms, skin) -> SourceNode | None:
        raw = self.reader.nodes_raw[index]
        mesh_raw = self.raw["meshes"][raw["mesh"]]
        default_w = raw.get("weights") or mesh_raw.get("weights")
        default_w = np.asarray(default_w, dtype=np.float64) if default_w else None
        track = self.weight_tracks.get(index)
        if track is None and raw.get("weights") is None:
            track = self.mesh_weight_tracks.get(raw["mesh"])
        self._check_weight_count(index, node, deforms, default_w, track)
        skin_raw = ref(self.raw.get("skins"), skin, "skin", f"/nodes/{index}/skin") if skin is not None else None
        joints, ibm = self._skin(skin_raw, skin) if skin_raw is not None else (None, None)
        moving = track is not None or (
            joints is not None and self._skin_moves(joints))
        label = node.name or f"node{index}"
        if moving and not self.options.bake:
            self.diag.warn("HW-W-GLTF-NOT-BAKED", f"deforming animation of '{label}' not baked "
                           f"(--no-bake): rest pose kept", f"/nodes/{index}")
            moving = False
        times = np.array([0.0])
        if moving and self.clip_length > 0:
            count = int(round(self.clip_length * self.options.bake_fps)) + 1
            vertices = count * sum(len(p.positions) for p in mesh.primitives)
            if count > MAX_BAKED_FRAMES or vertices > self.options.limits.max_vertices:
                raise LimitError(f"baking {count} frames ({vertices} vertices) exceeds the limits "
                                 f"({MAX_BAKED_FRAMES} frames, {self.options.limits.max_vertices} vertices); "
                                 f"lower --bake-fps or use --no-bake", code="HW-E-LIMIT-FRAMES",
                                 where=f"/nodes/{index}")
            times = np.linspace(0.0, self.clip_length, max(count, 2))
        morph_key = None
        if skin is None:   # the same morph of the same mesh: posed (and baked) once
            morph_key = (raw["mesh"], None if default_w is None else default_w.tobytes(),
                         id(track) if moving else None)
            if morph_key in self.morphed:
                node.mesh, node.baked = self.morphed[morph_key]
                return None
        weights = None
        if track is not None and moving:
            weights = evaluate(track, times)
        jm = None
        if joints is not None:
            world = self._world_at(times if moving else None, joints)
            jm = np.stack([world[j] @ ibm[k] for k, j in enumerate(joints)], axis=1)  # (T, J, 4, 4)
        if weights is None and default_w is not None:
            weights = np.broadcast_to(default_w, (len(times), len(default_w)))
        posed = [pose_frames(p, d, weights, jm, len(times)) for p, d in zip(mesh.primitives, deforms)]
        frames = [SourceMesh(name=mesh.name, primitives=[prims[f] for prims in posed], extras=mesh.extras)
                  for f in range(len(times))]
        if skin is not None:
            holder = SourceNode(name=f"{label}#skinned", path=f"/nodes/{index}")
            if len(frames) > 1:
                holder.baked = BakedFrames(times, frames)
            else:
                holder.mesh = frames[0]
            return holder
        if len(frames) > 1:
            node.baked = BakedFrames(times, frames)
        else:
            node.mesh = frames[0]
        self.morphed[morph_key] = (node.mesh, node.baked)
        return None

    def _check_weight_count(self, index: int, node: SourceNode, deforms, default_w, track) -> None:
        """Warn when a node's (or its mesh's) weights or their animation give another count than
        the mesh has morph targets (glTF 2.0 3.7.2.2 says they MUST match): a missing weight
        poses as 0, an extra one is ignored."""
        targets = max(len(d.target_positions) for d in deforms)
        label = node.name or f"node{index}"
        for what, count in (("weights", None if default_w is None else len(default_w)),
                            ("animated weights", None if track is None else track.values.shape[-1])):
            if count is not None and count != targets:
                self.diag.warn("HW-W-GLTF-WEIGHTS-COUNT", f"{what} of '{label}' have {count} values for "
                               f"{targets} morph targets: a missing weight is 0, an extra one ignored",
                               f"/nodes/{index}")

    def _skin(self, skin_raw: dict, skin: int):
        joints = skin_raw.get("joints") or []
        for j in joints:
            ref(self.reader.nodes_raw, j, "node", f"/skins/{skin}/joints")
        if skin_raw.get("inverseBindMatrices") is not None:
            m = read_accessor(self.reader.asset, skin_raw["inverseBindMatrices"], where=f"/skins/{skin}")
            if m.shape != (len(joints), 16):
                raise FormatError("inverseBindMatrices do not match the joints", code="HW-E-GLTF-SKIN",
                                  where=f"/skins/{skin}")
            ibm = m.reshape(-1, 4, 4).transpose(0, 2, 1)
        else:
            ibm = np.tile(np.eye(4), (len(joints), 1, 1))
        return joints, ibm

    def _skin_moves(self, joints) -> bool:
        moving = set(self.node_tracks)
        for j in joints:
            n = j
            while True:
                if n in moving:
                    return True
                if n not in self.reader.parents:
                    break
                n = self.reader.parents[n]
        return False

    def _world_at(self, times: np.ndarray | None, joints) -> dict[int, np.ndarray]:
        """(T, 4, 4) world matrices at `times` (None: the rest pose, T = 1) of the
        joints and their ancestors, all times at once, parents before children."""
        from .scenebuild import trs_matrices
        if not hasattr(self, "_rest"):
            self._prepare_pose()
        need: set[int] = set()
        for j in joints:
            while j not in need:
                need.add(j)
                if j not in self.reader.parents:
                    break
                j = self.reader.parents[j]
        count = 1 if times is None else len(times)
        world: dict[int, np.ndarray] = {}
        for i in self._order:
            if i not in need:
                continue
            if times is not None and i in self._rest_trs:
                parts = {k: np.broadcast_to(v, (count, len(v))) for k, v in self._rest_trs[i].items()}
                for track in self.node_tracks[i]:
                    parts[track.path] = evaluate(track, times)
                local = trs_matrices(parts["translation"], parts["rotation"], parts["scale"])
            else:
                local = np.broadcast_to(self._rest[i], (count, 4, 4))
            parent = self.reader.parents.get(i)
            world[i] = local if parent is None else world[parent] @ local
        return world

    def _prepare_pose(self) -> None:
        from .gltf import node_matrix
        from .scenebuild import matrix_to_trs
        nodes = self.reader.nodes_raw
        self._rest = {i: node_matrix(raw, f"/nodes/{i}") for i, raw in enumerate(nodes)}
        self._rest_trs = {}
        for i in self.node_tracks:
            raw = nodes[i]
            if raw.get("matrix") is not None:
                tr, q, sc = matrix_to_trs(self._rest[i])
            else:
                tr = np.asarray(raw.get("translation", [0, 0, 0]), dtype=np.float64)
                q = np.asarray(raw.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
                sc = np.asarray(raw.get("scale", [1, 1, 1]), dtype=np.float64)
            self._rest_trs[i] = {"translation": tr, "rotation": q, "scale": sc}
        depth: dict[int, int] = {}  # each node's depth computed once: a long chain stays linear
        for i in range(len(nodes)):
            chain, n = [], i
            while n not in depth and n in self.reader.parents:
                chain.append(n)
                n = self.reader.parents[n]
            d = depth.setdefault(n, 0)
            for m in reversed(chain):
                d += 1
                depth[m] = d
        self._order = sorted(range(len(nodes)), key=lambda i: depth[i])


def _shape(values: np.ndarray, keys: int, width: int, interp: str, where: str) -> np.ndarray:
    per_key = 3 if interp == "CUBICSPLINE" else 1
    if values.size != keys * per_key * width:
        raise FormatError(f"animation output has {values.size} values, expected {keys * per_key * width}",
                          code="HW-E-GLTF-ANIMATION", where=where)
    return values.reshape(keys, per_key, width) if per_key == 3 else values.reshape(keys, width)


def _weight_track(times: np.ndarray, values: np.ndarray, interp: str, where: str) -> Track:
    """A morph weight channel's track: per key one weight per target (three for a cubic spline)."""
    per_key = 3 if interp == "CUBICSPLINE" else 1
    if values.size % (len(times) * per_key):
        raise FormatError(f"animation output has {values.size} values, not a whole number of weights "
                          f"for each of {len(times)} keys", code="HW-E-GLTF-ANIMATION", where=where)
    return Track("weights", times, values.reshape(len(times), -1) if per_key == 1
                 else values.reshape(len(times), 3, -1), interp)


def _pointer(pointer) -> tuple[str | None, int | None, int | None, int | None]:
    """(TRS or weights path, node, None, None), (None, None, material, None) or (None, None,
    None, mesh: its weights) of a KHR_animation_pointer JSON pointer; all None: not mapped."""
    if not isinstance(pointer, str):
        return None, None, None, None
    parts = pointer.strip("/").split("/")
    if len(parts) == 3 and parts[0] == "nodes" and parts[1].isdigit() and (parts[2] in WIDTH
                                                                           or parts[2] == "weights"):
        return parts[2], int(parts[1]), None, None
    if len(parts) == 3 and parts[0] == "meshes" and parts[1].isdigit() and parts[2] == "weights":
        return None, None, None, int(parts[1])
    if (len(parts) == 4 and parts[0] == "materials" and parts[1].isdigit()
            and parts[2] == "pbrMetallicRoughness" and parts[3] == "baseColorFactor"):
        return None, None, int(parts[1]), None
    return None, None, None, None

