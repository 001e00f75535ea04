"""glTF mesh primitives to `SourcePrimitive`s: every primitive mode, Draco, morph targets, skins.

- Modes (glTF 2.0 section 3.7.2.1): POINTS, LINES, LINE_LOOP, LINE_STRIP,
  TRIANGLES, TRIANGLE_STRIP (odd triangles re-wound so all stay
  counter-clockwise), TRIANGLE_FAN; indexed or not.  Degenerate triangles
  of strips and fans (a repeated index, used to stitch strips) are dropped
  here; the encoder drops any others.
- Attributes: POSITION, NORMAL, TEXCOORD_0 (the material's
  KHR_texture_transform applied, then v flipped to the OpenGL origin at the
  image's lower left, as HoloWeb textures use), COLOR_0 (RGB or
  RGBA, float or normalized integers); any integer or normalized type
  (KHR_mesh_quantization).  Other attributes are reported once and dropped.
- KHR_draco_mesh_compression: the bufferView is decoded with DracoPy and its
  attributes taken by their unique ids.
- Morph targets and skins are kept as `Deform` data beside the primitive so
  the importer can pose it at any time (`pose`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..diagnostics import Diagnostics
from ..compress import threads
from ..compress.aot import entry, njit
from ..errors import FormatError, UnsupportedError
from .gltf_accessors import normalized_to_float, read_accessor, ref
from .scenebuild_source import SourcePrimitive

MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES",
         5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}
KNOWN_ATTRIBUTES = {"POSITION", "NORMAL", "TEXCOORD_0", "COLOR_0", "JOINTS_0", "WEIGHTS_0", "TANGENT"}


@dataclasses.dataclass
class Deform:
    """What moves a primitive's vertices: morph target deltas and skin joints/weights."""

    target_positions: list[np.ndarray] = dataclasses.field(default_factory=list)
    target_normals: list[np.ndarray | None] = dataclasses.field(default_factory=list)
    joints: np.ndarray | None = None    # (N, 4k) joint indices into the skin's joints
    weights: np.ndarray | None = None   # (N, 4k)
    _frame_invariant: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)

    @property
    def morphs(self) -> bool:
        return bool(self.target_positions)

    def morph_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The targets' position deltas as one (T, N * 3) array and the normal deltas ((0, 0)
        unless every target has them): stacked once, not per posed frame."""
        if "morph" not in self._frame_invariant:
            n = len(self.target_positions[0])
            if any(np.shape(t) != (n, 3) for t in self.target_positions + [t for t in self.target_normals
                                                                            if t is not None]):
                raise FormatError("morph target POSITION or NORMAL is not VEC3", code="HW-E-GLTF-ACCESSOR")
            dp = np.stack(self.target_positions).reshape(len(self.target_positions), 3 * n)
            dn = np.zeros((0, 0))
            if all(t is not None for t in self.target_normals):
                dn = np.stack(self.target_normals).reshape(len(self.target_normals), 3 * n)
            self._frame_invariant["morph"] = (np.ascontiguousarray(dp, np.float64),
                                              np.ascontiguousarray(dn, np.float64))
        return self._frame_invariant["morph"]

    def skin_arrays(self, joint_count: int) -> tuple[np.ndarray, np.ndarray]:
        """(joints, weights normalized to sum 1 per vertex; all zero stays zero), once per
        skin size; FormatError when a joint index is not one of the skin's."""
        key = ("skin", joint_count)
        if key not in self._frame_invariant:
            if self.weights.shape != self.joints.shape:
                raise FormatError("WEIGHTS_0 and JOINTS_0 differ in shape", code="HW-E-GLTF-SKIN")
            if self.joints.max(initial=0) >= joint_count or self.joints.min(initial=0) < 0:
                raise FormatError("JOINTS_0 names a joint the skin does not have", code="HW-E-GLTF-SKIN")
            total = self.weights.sum(axis=1, keepdims=True)
            self._frame_invariant[key] = (np.ascontiguousarray(self.joints, np.int64),
                                          np.ascontiguousarray(self.weights / np.where(total > 0, total, 1.0),
                                                               np.float64))
        return self._frame_invariant[key]


def read_primitive(asset, mesh_index: int, prim_index: int, uv_transforms: list,
                   diag: Diagnostics, reported: set) -> tuple[SourcePrimitive | None, Deform]:
    """The primitive `prim_index` of mesh `mesh_index` and its deformation data.

    `uv_transforms[m]` is material m's KHR_texture_transform as a 3x3 matrix
    on (u, v, 1) in glTF's UV space, or None.
    """
    where = f"/meshes/{mesh_index}/primitives/{prim_index}"
    prim = asset.raw["meshes"][mesh_index]["primitives"][prim_index]
    if not isinstance(prim, dict) or not isinstance(prim.get("attributes"), dict):
        raise FormatError("primitive has no attributes", code="HW-E-GLTF-SCHEMA", where=where)
    attrs = prim["attributes"]
    mode = prim.get("mode", 4)
    if mode not in MODES:
        raise FormatError(f"unknown primitive mode {mode!r}", code="HW-E-GLTF-SCHEMA", where=where + "/mode")
    for name in sorted(set(attrs) - KNOWN_ATTRIBUTES):
        if name not in reported:
            reported.add(name)
            diag.warn("HW-W-GLTF-ATTRIBUTE-DROPPED",
                      f"vertex attribute {name} has no HoloWeb equivalent; dropped", where)
    draco = (prim.get("extensions") or {}).get("KHR_draco_mesh_compression")
    if draco is not None:
        data, indices = _draco(asset, draco, where)
        if "draco" not in reported:   # glTF-Transform's guard: decoding a lossy codec, then coding again
            reported.add("draco")
            diag.warn("HW-W-REQUANTIZE", "geometry decoded from KHR_draco_mesh_compression (already "
                      "quantized) is quantized again for HoloWeb's streams; the losses add up", where)
    else:
        if "POSITION" not in attrs:
            raise FormatError("primitive has no POSITION", code="HW-E-GLTF-SCHEMA", where=where)
        data = {name: read_accessor(asset, attrs[name], where=f"{where}/attributes/{name}")
                for name in attrs if name in KNOWN_ATTRIBUTES}
        indices = None
        if prim.get("indices") is not None:
            indices = read_accessor(asset, prim["indices"], normalize=False,
                                    where=where + "/indices")[:, 0]
    positions = np.asarray(data["POSITION"], dtype=np.float64)
    if positions.shape[1] != 3:
        raise FormatError("POSITION is not VEC3", code="HW-E-GLTF-ACCESSOR", where=where)
    n = len(positions)
    for name, arr in data.items():
        if len(arr) != n:
            raise FormatError(f"attribute {name} has {len(arr)} elements, POSITION has {n}",
                              code="HW-E-GLTF-ACCESSOR", where=f"{where}/attributes/{name}")
    if indices is None:
        indices = np.arange(n, dtype=np.int64)
    elif len(indices) and (indices.min() < 0 or indices.max() >= n):
        raise FormatError(f"index {int(indices.max())} is past the {n} vertices",
                          code="HW-E-GLTF-INDEX", where=where + "/indices")
    out = SourcePrimitive(positions=positions)
    if "NORMAL" in data and data["NORMAL"].shape[1] == 3:
        nrm = np.asarray(data["NORMAL"], dtype=np.float64)
        length = np.linalg.norm(nrm, axis=1, keepdims=True)
        out.normals = nrm / np.where(length > 0, length, 1.0)
    material = prim.get("material")
    if material is not None:
        ref(uv_transforms, material, "material", where + "/material")
        out.material = material
    if "TEXCOORD_0" in data and data["TEXCOORD_0"].shape[1] == 2:
        uv = np.asarray(data["TEXCOORD_0"], dtype=np.float64)
        transform = uv_transforms[material] if material is not None else None
        if transform is not None:
            uv = uv @ transform[:2, :2].T + transform[:2, 2]
        uv = uv.copy()
        uv[:, 1] = 1.0 - uv[:, 1]
        out.texcoords = uv
    if "COLOR_0" in data and data["COLOR_0"].shape[1] in (3, 4):
        out.colors = np.clip(np.asarray(data["COLOR_0"], dtype=np.float64), 0.0, 1.0)
    _set_topology(out, MODES[mode], indices)
    deform = Deform()
    for k, target in enumerate(prim.get("targets") or []):
        twhere = f"{where}/targets/{k}"
        if not isinstance(target, dict):
            raise FormatError("morph target is not an object", code="HW-E-GLTF-SCHEMA", where=twhere)
        dp = read_accessor(asset, target["POSITION"], where=twhere) if "POSITION" in target else np.zeros((n, 3))
        dn = read_accessor(asset, target["NORMAL"], where=twhere) if "NORMAL" in target else None
        if len(dp) != n or (dn is not None and len(dn) != n):
            raise FormatError("morph target size differs from POSITION", code="HW-E-GLTF-ACCESSOR",
                              where=twhere)
        deform.target_positions.append(dp)
        deform.target_normals.append(dn)
    if "JOINTS_0" in data and "WEIGHTS_0" in data:
        deform.joints = np.asarray(data["JOINTS_0"], dtype=np.int64)
        deform.weights = np.asarray(data["WEIGHTS_0"], dtype=np.float64)
    return out, deform


def _set_topology(out: SourcePrimitive, mode: str, idx: np.ndarray) -> None:
    idx = np.asarray(idx, dtype=np.int64)
    if mode == "POINTS":
        out.points = idx
    elif mode == "LINES":
        out.lines = idx[:len(idx) // 2 * 2].reshape(-1, 2)
    elif mode == "LINE_STRIP":
        out.lines = np.stack([idx[:-1], idx[1:]], axis=1) if len(idx) >= 2 else np.zeros((0, 2), np.int64)
    elif mode == "LINE_LOOP":
        out.lines = (np.stack([idx, np.roll(idx, -1)], axis=1) if len(idx) >= 2
                     else np.zeros((0, 2), np.int64))
    elif mode == "TRIANGLES":
        out.triangles = idx[:len(idx) // 3 * 3].reshape(-1, 3)  # the encoder drops degenerate ones
    else:
        if mode == "TRIANGLE_STRIP":
            i = np.arange(max(len(idx) - 2, 0))
            odd = i % 2 == 1
            tris = np.stack([idx[i], idx[i + 1 + odd], idx[i + 2 - odd]], axis=1)
        else:  # TRIANGLE_FAN
            i = np.arange(1, max(len(idx) - 1, 1))
            tris = np.stack([idx[i], idx[i + 1], np.full(len(i), idx[0] if len(idx) else 0)], axis=1) \
                if len(idx) >= 3 else np.zeros((0, 3), np.int64)
        keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
        out.triangles = tris[keep]


def _draco(asset, ext: dict, where: str) -> tuple[dict, np.ndarray]:
    """Decode a KHR_draco_mesh_compression bufferView to attribute arrays and indices."""
    import DracoPy
    if not isinstance(ext, dict) or not isinstance(ext.get("attributes"), dict):
        raise FormatError("Draco extension without attributes", code="HW-E-GLTF-SCHEMA", where=where)
    view = ref(asset.raw.get("bufferViews") or [], ext.get("bufferView"), "bufferView", where)
    buffer = ref(asset.buffers, view.get("buffer"), "buffer", where)
    start, length = view.get("byteOffset", 0), view.get("byteLength", 0)
    if not isinstance(start, int) or not isinstance(length, int) or start + length > len(buffer):
        raise FormatError("Draco bufferView runs past its buffer", code="HW-E-GLTF-BUFFERVIEW", where=where)
    try:
        mesh = DracoPy.decode(bytes(buffer[start:start + length]))
    except Exception as exc:  # DracoPy raises its own and ValueError/RuntimeError types
        raise FormatError(f"Draco data does not decode ({type(exc).__name__})", code="HW-E-GLTF-DRACO",
                          where=where) from None
    data = {}
    for name, uid in ext["attributes"].items():
        if name not in KNOWN_ATTRIBUTES:
            continue
        attr = mesh.get_attribute_by_unique_id(uid) if isinstance(uid, int) else None
        if attr is None:
            raise FormatError(f"Draco stream has no attribute id {uid!r} for {name}",
                              code="HW-E-GLTF-DRACO", where=where)
        values = np.asarray(attr["data"])
        if values.dtype.kind in "iu" and name in ("NORMAL", "TEXCOORD_0", "COLOR_0", "WEIGHTS_0"):
            values = normalized_to_float(values)
        data[name] = values.reshape(len(values), -1).astype(np.float64 if values.dtype.kind == "f"
                                                             or name != "JOINTS_0" else np.int64)
    if "POSITION" not in data:
        raise FormatError("Draco primitive has no POSITION", code="HW-E-GLTF-DRACO", where=where)
    faces = getattr(mesh, "faces", None)
    indices = np.asarray(faces, dtype=np.int64).ravel() if faces is not None and len(faces) else None
    return data, indices


def pose_frames(prim: SourcePrimitive, deform: Deform, weights: np.ndarray | None,
                joint_matrices: np.ndarray | None, count: int) -> list[SourcePrimitive]:
    """The primitive at each of `count` frames: morph `weights` (count, W) applied, then skinned
    by (count, J, 4, 4) `joint_matrices` (glTF 2.0 sections 3.7.2.2, 3.7.3.3); normals
    renormalized.  None: not morphed, not skinned.

    What does not change between frames (stacked targets, normalized weights, the joint index
    check) is kept on `deform`, and all frames are posed by one kernel (`_posed_frames`; one
    call per frame cost ~20 us of Python each, 903 frames in 24_animation_pointer), its two
    halves on two threads; each frame's arrays are rows of one (count, N, 3) array."""
    positions = np.ascontiguousarray(prim.positions, dtype=np.float64)
    normals = None if prim.normals is None else np.ascontiguousarray(prim.normals, dtype=np.float64)
    w, dp, dn = np.zeros((count, 0)), _NONE_2D, _NONE_2D
    if deform.morphs and weights is not None:
        dp, dn = deform.morph_arrays()
        given = np.asarray(weights, dtype=np.float64).reshape(count, -1)
        w = np.zeros((count, len(dp)))
        used = min(len(dp), given.shape[1])
        w[:, :used] = given[:, :used]
    joints, wts, rows = _NONE_JOINTS, _NONE_2D, np.zeros((count, 0, 12))
    if joint_matrices is not None and deform.joints is not None:
        matrices = np.asarray(joint_matrices, dtype=np.float64)
        joints, wts = deform.skin_arrays(matrices.shape[1])
        rows = np.ascontiguousarray(matrices[:, :, :3, :]).reshape(count, -1, 12)
    if normals is None and not w.shape[1] and not rows.shape[1]:
        return [dataclasses.replace(prim, positions=positions) for _ in range(count)]
    out_p = np.empty((count, len(positions), 3))
    out_n = np.empty((count, len(positions) if normals is not None else 0, 3))
    given_n = _NONE_2D if normals is None else normals
    threads.both(lambda h: _posed_frames(positions, given_n, w[h[0]:h[1]], dp, dn, joints, wts, rows[h[0]:h[1]],
                                         out_p[h[0]:h[1]], out_n[h[0]:h[1]]), threads.halves(count))
    return [dataclasses.replace(prim, positions=out_p[f], normals=None if normals is None else out_n[f])
            for f in range(count)]


_NONE_2D = np.zeros((0, 0))
_NONE_JOINTS = np.zeros((0, 0), np.int64)


@entry
@njit(cache=True, nogil=True)
def _posed_frames(positions, normals, w, dp, dn, joints, weights, rows, out_p, out_n):
    """Per frame f: positions (N, 3) plus the morph deltas dp (T, 3N) weighted by w[f] (T,),
    then skinned by the weighted sum of the rows[f] (J, 12) (the joints' 3x4 matrices) named
    by joints (N, K), into out_p[f]; normals (N, 3, or 0 rows: none) the same with dn (T, 3N,
    or 0 rows: not morphed) and the linear part only, then renormalized (zero stays zero),
    into out_n[f]."""
    count = positions.shape[0]
    with_normals = normals.shape[0] == count and count > 0
    morph_normals = dn.shape[0] == w.shape[1] and w.shape[1] > 0
    skinned = rows.shape[1] > 0
    m = np.empty(12)
    for f in range(out_p.shape[0]):
        wf = w[f]
        rf = rows[f]
        for i in range(count):
            px, py, pz = positions[i, 0], positions[i, 1], positions[i, 2]
            nx = ny = nz = 0.0
            if with_normals:
                nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
            for t in range(wf.shape[0]):
                px += wf[t] * dp[t, 3 * i]
                py += wf[t] * dp[t, 3 * i + 1]
                pz += wf[t] * dp[t, 3 * i + 2]
                if with_normals and morph_normals:
                    nx += wf[t] * dn[t, 3 * i]
                    ny += wf[t] * dn[t, 3 * i + 1]
                    nz += wf[t] * dn[t, 3 * i + 2]
            if skinned:
                for c in range(12):
                    m[c] = 0.0
                for k in range(joints.shape[1]):
                    wk = weights[i, k]
                    j = joints[i, k]
                    for c in range(12):
                        m[c] += wk * rf[j, c]
                px, py, pz = (m[0] * px + m[1] * py + m[2] * pz + m[3], m[4] * px + m[5] * py + m[6] * pz + m[7],
                              m[8] * px + m[9] * py + m[10] * pz + m[11])
                nx, ny, nz = (m[0] * nx + m[1] * ny + m[2] * nz, m[4] * nx + m[5] * ny + m[6] * nz,
                              m[8] * nx + m[9] * ny + m[10] * nz)
            out_p[f, i, 0] = px
            out_p[f, i, 1] = py
            out_p[f, i, 2] = pz
            if with_normals:
                length = np.sqrt(nx * nx + ny * ny + nz * nz)
                if length > 0:
                    nx, ny, nz = nx / length, ny / length, nz / length
                out_n[f, i, 0] = nx
                out_n[f, i, 1] = ny
                out_n[f, i, 2] = nz


def require_supported(raw: dict, supported: set[str]) -> None:
    """Refuse assets that require an extension hwtool does not implement (exit code 4)."""
    required = raw.get("extensionsRequired") or []
    missing = sorted(set(e for e in required if isinstance(e, str)) - supported)
    if missing:
        raise UnsupportedError(f"required glTF extension(s) not supported: {', '.join(missing)}",
                               code="HW-E-GLTF-EXTENSION", where="/extensionsRequired")
