"""Wavefront OBJ (+ MTL) importer: `read(path, options, diag) -> Scene`.

Why a parser of our own rather than trimesh's: trimesh's OBJ loader merges
groups into one mesh per material, drops `l` and `p` elements, fan-triangulates
concave polygons (triangles outside the outline) and replaces a broken `.mtl`
silently.  Every one of those is something this importer must keep or report,
and the format is small, so it is read here statement by statement: `obj_parse`
turns the statements into arrays, `obj_mtl` reads the material libraries, and
this module makes the scene of them.

Mapping (documented in docs/import-mapping.md, "OBJ"; spec 4.1 units, 6.4.2 groups,
6.4.3 Geoms, 9.1 materials and textures):

- Units: OBJ has none.  The default assumption is metres (as glTF, and what
  Blender, Maya and most scanners write), so coordinates are multiplied by 100
  to centimetres (spec 4.1); `ConvertOptions.obj_meters_per_unit` changes it
  (metres per OBJ unit; 0.01 for files authored in centimetres).  +Y is up, as in HoloWeb.
- `o` objects and `g` groups become Group nodes (object > group), in file order;
  a `g` with several names becomes one group named by all of them.
- Faces, lines and points of one (object, group, material) become up to three
  Geoms (triangles, lines, points), each with the Geom material index of its
  `usemtl` material.  Polygons are triangulated by `polygons.triangulate`
  (concave ones by ear clipping in their own plane).
- Vertices are the distinct (v, vt, vn) combinations a face uses, so hard
  edges and UV seams stay sharp.  Vertex colours (`v x y z r g b`) are kept;
  the `w` of `v` and `vt` is ignored (only rational curves use it).
- `.mtl` materials become Material nodes (`obj_mtl`), `map_Kd` images Texture nodes
  holding the original image bytes.  A missing or unreadable `.mtl` or image
  is a warning, not an error.  References resolve only inside the input's
  folder unless `options.allow_external`.
- Malformed statements (bad numbers, indices out of range) are a one-line
  `FormatError` with line:column.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import UsageError
from .obj_mtl import load_materials
from .obj_parse import Bucket, ObjData, decode_text, parse_obj

# ---------------------------------------------------------------------------------------------
# OBJ -> SourceScene


def _corner_arrays(bucket: Bucket):
    c = bucket.corners
    return c[:, 0], c[:, 1], c[:, 2]


def _face_primitive(data: ObjData, bucket: Bucket, material: int | None, where: str,
                    diag: Diagnostics):
    """The triangles of a bucket as one SourcePrimitive (None when it has no usable face)."""
    from .scenebuild_source import SourcePrimitive
    from .polygons import repair_normals, triangulate

    sizes = np.asarray(bucket.face_sizes, dtype=np.int64)
    v, t, n = _corner_arrays(bucket)
    small = sizes < 3
    if small.any():
        diag.warn("HW-W-OBJ-DEGENERATE-FACE", f"{int(small.sum())} face(s) with fewer than 3 "
                  "corners dropped", where=where)
    if not (sizes >= 3).any():
        return None
    use_t = len(t) > 0 and bool(np.all(t >= 0))
    use_n = len(n) > 0 and bool(np.all(n >= 0))
    for name, arr, used in (("texture coordinates", t, use_t), ("normals", n, use_n)):
        if not used and np.any(arr >= 0):
            diag.warn("HW-W-OBJ-PARTIAL-ATTRIBUTE", f"only some face corners have {name}; "
                      f"{name} dropped for this part", where=where)
    # the distinct (v, vt, vn) corners, as one int64 key where it fits (much faster); a part
    # without vt/vn leaves them out of the key, so huge faces cost no (C, 3) copies here
    columns = [v] + ([t] if use_t else []) + ([n] if use_n else [])
    spans = [int(c.max()) + 1 for c in columns]
    if float(np.prod(np.asarray(spans, dtype=np.float64))) < 2.0 ** 62:
        packed = columns[0].copy()
        for c, span in zip(columns[1:], spans[1:]):
            packed *= span
            packed += c
        _, first, inverse = np.unique(packed, return_index=True, return_inverse=True)
        del packed
    else:
        _, first, inverse = np.unique(np.stack(columns, axis=1), axis=0, return_index=True,
                                      return_inverse=True)
    order = np.argsort(first, kind="stable")  # vertices in order of first use
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    corner_vertex = rank[inverse.reshape(-1)]
    del inverse, rank
    firsts = first[order]
    triangles = triangulate(sizes, data.positions[v])
    for k in range(0, len(triangles), 1 << 16):   # corner -> vertex indices in place, a block at a time
        triangles[k:k + (1 << 16)] = corner_vertex[triangles[k:k + (1 << 16)]]
    positions = data.positions[v[firsts]]
    texcoords = None
    if use_t:
        texcoords = data.texcoords[t[firsts]]  # v up, as SourceScene and HoloWeb want
    normals = None
    if use_n:
        normals, fixed = repair_normals(positions, triangles, data.normals[n[firsts]])
        if fixed:
            diag.warn("HW-W-OBJ-NORMALS", f"{fixed} zero-length normal(s) replaced by the normal "
                      "of the faces around the vertex", where=where)
    colors = data.colors[v[firsts]] if data.colors is not None else None
    return SourcePrimitive(positions=positions, triangles=triangles.astype(np.int64, copy=False),
                           normals=normals, colors=colors, texcoords=texcoords, material=material)


def _vertex_subset(data: ObjData, indices: np.ndarray):
    """(positions, colors, remapped indices) of the vertices `indices` uses."""
    used, remapped = np.unique(indices, return_inverse=True)
    colors = data.colors[used] if data.colors is not None else None
    return data.positions[used], colors, remapped.reshape(indices.shape)


def _line_primitive(data: ObjData, bucket: Bucket, material: int | None, where: str,
                    diag: Diagnostics):
    from .scenebuild_source import SourcePrimitive

    segments = []
    offset = 0
    corners = np.asarray(bucket.line_corners, dtype=np.int64)
    short = 0
    for size in bucket.line_sizes:
        chain = corners[offset:offset + size]
        offset += size
        if size < 2:
            short += 1
            continue
        segments.append(np.stack([chain[:-1], chain[1:]], axis=1))
    if short:
        diag.warn("HW-W-OBJ-DEGENERATE-LINE", f"{short} line(s) with fewer than 2 vertices dropped",
                  where=where)
    if not segments:
        return None
    positions, colors, lines = _vertex_subset(data, np.concatenate(segments))
    return SourcePrimitive(positions=positions, lines=lines, colors=colors, material=material)


def _point_primitive(data: ObjData, bucket: Bucket, material: int | None):
    from .scenebuild_source import SourcePrimitive

    if not bucket.points:
        return None
    # one point per vertex: `p 1 2` twice draws the same points
    used = np.unique(np.asarray(bucket.points, dtype=np.int64))
    colors = data.colors[used] if data.colors is not None else None
    return SourcePrimitive(positions=data.positions[used], points=np.arange(len(used)),
                           colors=colors, material=material)


def to_source(data: ObjData, path: Path, options, diag: Diagnostics):
    """The parsed file as a `SourceScene` (hierarchy object > group, one mesh per node)."""
    from .scenebuild_source import SourceMaterial, SourceMesh, SourceNode, SourceScene

    index_by_name, materials, textures = load_materials(data, path, options, diag)
    missing: dict[str, int] = {}

    def material_index(name: str) -> int | None:
        if not name:
            return None
        if name not in index_by_name:
            missing[name] = 1
            index_by_name[name] = len(materials)
            materials.append(SourceMaterial(name=name, base_color=(0.8, 0.8, 0.8, 1.0),
                                            metallic=0.0, roughness=1.0))
        return index_by_name[name]

    roots: list = []
    object_nodes: dict[str, SourceNode] = {}
    group_nodes: dict[tuple[str, str], SourceNode] = {}

    def node_for(obj: str, group: str) -> SourceNode:
        if (obj, group) in group_nodes:
            return group_nodes[(obj, group)]
        if obj and obj not in object_nodes:
            object_nodes[obj] = SourceNode(name=obj, path=f"o {obj}")
            roots.append(object_nodes[obj])
        parent = object_nodes.get(obj)
        if group or parent is None:
            label = group or path.stem
            node = SourceNode(name=label, path=(f"o {obj}/" if obj else "") + f"g {label}")
            (parent.children if parent is not None else roots).append(node)
        else:
            node = parent
        group_nodes[(obj, group)] = node
        return node

    for bucket in data.buckets:
        node = node_for(bucket.object_name, bucket.group_name)
        where = node.path
        mat = material_index(bucket.material)
        prims = [p for p in (_face_primitive(data, bucket, mat, where, diag) if bucket.face_sizes else None,
                             _line_primitive(data, bucket, mat, where, diag) if bucket.line_sizes else None,
                             _point_primitive(data, bucket, mat)) if p is not None]
        if not prims:
            continue
        if node.mesh is None:
            node.mesh = SourceMesh(name=node.name, primitives=[])
        node.mesh.primitives.extend(prims)
    if missing:
        diag.warn("HW-W-OBJ-MATERIAL-MISSING", "materials used but not defined in any loaded "
                  f".mtl: {', '.join(sorted(missing))} (default grey)")
    if data.ignored:
        listed = ", ".join(f"{k} x{v}" for k, v in sorted(data.ignored.items()))
        diag.info("HW-I-OBJ-IGNORED", f"statements without a HoloWeb equivalent ignored: {listed}")
    unit = float(options.obj_meters_per_unit)
    if not (unit > 0) or unit == float("inf"):
        raise UsageError(f"obj_meters_per_unit must be a positive number, not {unit}",
                         code="HW-E-USAGE-UNITS")
    return SourceScene(name=path.stem, roots=roots, materials=materials, textures=textures,
                       meters_per_unit=unit, up_axis="Y")


def read(path: Path, options, diag: Diagnostics):
    """Read an OBJ file (and its .mtl and images) into a HoloWeb Scene."""
    from .scenebuild import build_scene

    path = Path(path)
    data = parse_obj(decode_text(path.read_bytes()), diag, options.limits.max_vertices)
    return build_scene(to_source(data, path, options, diag), options, diag)
