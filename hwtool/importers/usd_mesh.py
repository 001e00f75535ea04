"""USD geometry to `SourcePrimitive`s: Mesh (primvars, GeomSubsets), Points, BasisCurves, gprims.

The Geom geometry of spec 6.4.3: triangles, lines and points (spec 12.3-12.4).

Primvars are expanded to face corners by their interpolation (constant,
uniform = per face, vertex/varying = per point, faceVarying = per corner),
then corners with equal attributes are merged into vertices, so seams and hard
edges stay sharp while smooth meshes keep one vertex per point.  Polygons are
triangulated by `polygons.triangulate` (ear clipping for concave ones);
``orientation = "leftHanded"`` reverses the winding so front faces are
counter-clockwise as the SourceScene wants.  ``st`` keeps USD's v-up
convention, which is SourceScene's (the glTF importer flips to it).

A GeomSubset family ``materialBind`` splits a mesh into one primitive per
subset (faces in no subset form one more).  Subdivision surfaces are imported
as their control cage (reported once per stage).

Implicit gprims (Cube, Sphere, Cylinder, Cone, Capsule) are tessellated with
trimesh at a fixed, stated resolution so they are visible at all.
"""

from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdShade

from ..diagnostics import Diagnostics
from ..errors import LimitError
from .polygons import repair_normals, triangulate
from .scenebuild_source import SourcePrimitive
from .scenebuild_tracks import Track
from .usd_stage import attr_value, float_rows

GPRIM_SECTIONS = 32  # segments around cylinders, cones, capsules and spheres


def expand(values: np.ndarray | None, interpolation: str, counts: np.ndarray, indices: np.ndarray,
           n_points: int) -> np.ndarray | None:
    """Per-corner values of a primvar, or None when its length does not fit its interpolation."""
    if values is None or len(values) == 0:
        return None
    n_corners = len(indices)
    if interpolation == "constant":
        return np.repeat(values[:1], n_corners, axis=0)
    if interpolation == "uniform":
        return np.repeat(values, counts, axis=0) if len(values) == len(counts) else None
    if interpolation in ("vertex", "varying"):
        return values[indices] if len(values) >= n_points else None
    if interpolation == "faceVarying":
        return values if len(values) == n_corners else None
    return None


def _primvar(prim, name: str, time, width: int):
    """(flattened values, interpolation) of primvar `name`, or (None, None)."""
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    if not pv or not pv.HasValue():
        return None, None
    return float_rows(pv.ComputeFlattened(time), width), pv.GetInterpolation()


def _texcoord_primvar(prim, time):
    """The `st` primvar, else the first texCoord2f primvar (Blender writes `UVMap`)."""
    values, interp = _primvar(prim, "st", time, 2)
    if values is not None:
        return values, interp
    for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvars():
        if pv.GetTypeName() in (Sdf.ValueTypeNames.TexCoord2fArray,
                                Sdf.ValueTypeNames.TexCoord2dArray,
                                Sdf.ValueTypeNames.Float2Array) and pv.HasValue():
            return float_rows(pv.ComputeFlattened(time), 2), pv.GetInterpolation()
    return None, None


class MeshReader:
    """Reads the geometry prims of one stage; `material_of(prim)` gives material indices."""

    def __init__(self, diag: Diagnostics, material_of, max_vertices: int):
        self.diag = diag
        self.material_of = material_of
        self.max_vertices = max_vertices
        self.subdiv_seen = False
        self.tracks: list = []  # colour/opacity tracks made, times in time codes

    def attribute_tracks(self, prim) -> list:
        """Tracks of time-sampled constant displayColor/displayOpacity (-> Colorer/Opacator)."""
        out = []
        api = UsdGeom.PrimvarsAPI(prim)
        for name, path, width in (("displayColor", "color", 3), ("displayOpacity", "opacity", 1)):
            pv = api.GetPrimvar(name)
            if not pv or pv.GetInterpolation() != "constant":
                continue
            samples = pv.GetAttr().GetTimeSamples()
            if len(samples) < 2:
                continue
            values = [float_rows(pv.ComputeFlattened(Usd.TimeCode(t)), width) for t in samples]
            if any(v is None for v in values):
                continue
            out.append(Track(path, np.asarray(samples, dtype=np.float64),
                             np.stack([v[0] for v in values]), "LINEAR"))
        self.tracks.extend(out)
        return out

    # -- Mesh ---------------------------------------------------------------------------------
    def mesh(self, prim, time, with_tracks: bool = True, posed=None) -> list:
        """The mesh's primitives at `time`; `posed` (a `usd_skel.PosedFrame`) replaces its points
        and maps its normals (a skinned pose)."""
        mesh = UsdGeom.Mesh(prim)
        where = str(prim.GetPath())
        points = float_rows(attr_value(mesh.GetPointsAttr(), time), 3)
        if posed is not None and points is not None and len(posed.points) == len(points):
            points = posed.points
        else:
            posed = None
        counts = np.asarray(attr_value(mesh.GetFaceVertexCountsAttr(), time) or [], dtype=np.int64)
        indices = np.asarray(attr_value(mesh.GetFaceVertexIndicesAttr(), time) or [], dtype=np.int64)
        if max(len(indices), 0 if points is None else len(points)) > self.max_vertices:
            raise LimitError(f"mesh has more than {self.max_vertices} points or corners",
                             code="HW-E-LIMIT-VERTICES", where=where)
        if points is None or len(counts) == 0:
            if mesh.GetPointsAttr().HasAuthoredValue() and len(counts):
                self.diag.warn("HW-W-USD-TOPOLOGY", "mesh points are not an array of 3-vectors; "
                               "mesh skipped", where=where)
            return []
        if counts.sum() != len(indices) or np.any(counts < 0) or (
                len(indices) and (indices.min() < 0 or indices.max() >= len(points))):
            self.diag.warn("HW-W-USD-TOPOLOGY", "mesh topology is inconsistent (faceVertexCounts, "
                           "faceVertexIndices and points do not agree); mesh skipped", where=where)
            return []
        if not np.all(np.isfinite(points)):
            self.diag.warn("HW-W-USD-TOPOLOGY", "mesh has non-finite points; mesh skipped",
                           where=where)
            return []
        scheme = attr_value(mesh.GetSubdivisionSchemeAttr())
        if scheme and scheme != "none" and not self.subdiv_seen:
            self.subdiv_seen = True
            self.diag.info("HW-I-USD-SUBDIV", f"subdivision surfaces ({scheme}) are imported as "
                           "their control cage", where=where)
        left = attr_value(mesh.GetOrientationAttr()) == "leftHanded"
        if left:  # reverse each face's corners: starts stay, the rest is mirrored
            order = _reversed_corners(counts)
            indices = indices[order]
        else:
            order = None

        def corners(values, interp):
            out = expand(values, interp, counts, indices, len(points))
            if out is not None and order is not None and interp == "faceVarying":
                out = values[order]
            return out

        normals_v, normals_i = _primvar(prim, "normals", time, 3)
        if normals_v is None:
            normals_v = float_rows(attr_value(mesh.GetNormalsAttr(), time), 3)
            normals_i = mesh.GetNormalsInterpolation()
        n_c = corners(normals_v, normals_i) if normals_v is not None else None
        if n_c is not None and posed is not None:  # each corner's normal by its point's map
            n_c = np.einsum("ci,cij->cj", n_c, posed.linear[indices])
            n_c /= np.maximum(np.linalg.norm(n_c, axis=1, keepdims=True), 1e-30)
        colors_v, colors_i = _primvar(prim, "displayColor", time, 3)
        opac_v, opac_i = _primvar(prim, "displayOpacity", time, 1)
        st_v, st_i = _texcoord_primvar(prim, time)
        c_c = corners(colors_v, colors_i) if colors_v is not None and colors_i != "constant" else None
        o_c = corners(opac_v, opac_i) if opac_v is not None and opac_i != "constant" else None
        t_c = corners(st_v, st_i) if st_v is not None else None
        for name, given, got in (("normals", normals_v, n_c), ("st", st_v, t_c),
                                 ("displayColor", colors_v if colors_i != "constant" else None, c_c),
                                 ("displayOpacity", opac_v if opac_i != "constant" else None, o_c)):
            if given is not None and got is None:
                self.diag.warn("HW-W-USD-PRIMVAR", f"primvar {name} has a length that does not fit "
                               "its interpolation; ignored", where=where)
        if c_c is not None and o_c is not None:
            c_c = np.concatenate([c_c, o_c], axis=1)
        elif o_c is not None:
            c_c = np.concatenate([np.ones((len(o_c), 3)), o_c], axis=1)
        vertex_of_corner, vertex_point, attrs = _merge_corners(indices, [n_c, c_c, t_c])
        normals, colors, texcoords = attrs
        for name, arr in (("displayColor/displayOpacity", colors), ("st", texcoords)):
            if arr is not None and not np.all(np.isfinite(arr)):
                self.diag.warn("HW-W-USD-PRIMVAR", f"non-finite {name} values replaced by 0",
                               where=where)
                arr[~np.isfinite(arr)] = 0.0
        if colors is not None:
            colors = np.clip(colors, 0.0, 1.0)
        positions = points[vertex_point]
        corner_tris = triangulate(counts, points[indices])
        triangles = vertex_of_corner[corner_tris]
        face_of_corner = np.repeat(np.arange(len(counts)), counts)
        tri_face = face_of_corner[corner_tris[:, 0]] if len(corner_tris) else np.zeros(0, np.int64)

        groups = self._subsets(prim, len(counts), where)
        tracks = self.attribute_tracks(prim) if with_tracks else []
        prims = []
        for faces_mask, material in groups:
            tris = triangles[faces_mask[tri_face]] if faces_mask is not None else triangles
            if not len(tris):
                continue
            used, remap = np.unique(tris, return_inverse=True)
            remap = remap.reshape(-1, 3)
            part_normals = None
            if normals is not None:
                part_normals, fixed = repair_normals(positions[used], remap, normals[used])
                if fixed:
                    self.diag.warn("HW-W-USD-NORMALS", f"{fixed} zero-length normal(s) replaced by "
                                   "the normal of the faces around the vertex", where=where)
            prims.append(SourcePrimitive(
                positions=positions[used], triangles=remap,
                normals=part_normals,
                colors=None if colors is None else colors[used],
                texcoords=None if texcoords is None else texcoords[used],
                material=material, tracks=list(tracks)))
        return prims

    def _subsets(self, prim, n_faces: int, where: str):
        """[(face mask or None, material index)]: one per materialBind subset, plus the rest."""
        subsets = UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets()
        whole_material = self.material_of(prim)
        if not subsets:
            return [(None, whole_material)]
        out = []
        covered = np.zeros(n_faces, dtype=bool)
        for subset in subsets:
            if attr_value(subset.GetElementTypeAttr()) != UsdGeom.Tokens.face:
                continue
            ids = np.asarray(attr_value(subset.GetIndicesAttr()) or [], dtype=np.int64)
            ids = ids[(ids >= 0) & (ids < n_faces)]
            mask = np.zeros(n_faces, dtype=bool)
            mask[ids] = True
            mask &= ~covered  # a face in two subsets goes to the first
            covered |= mask
            out.append((mask, self.material_of(subset.GetPrim())))
        if not covered.all():
            out.append((~covered, whole_material))
        return out

    # -- Points, BasisCurves --------------------------------------------------------------------
    def points(self, prim, time) -> list:
        pts = float_rows(attr_value(UsdGeom.Points(prim).GetPointsAttr(), time), 3)
        if pts is None or not self._finite(pts, prim, "Points"):
            return []
        colors = self._vertex_colors(prim, time, len(pts))
        return [SourcePrimitive(positions=pts, points=np.arange(len(pts)), colors=colors,
                                material=self.material_of(prim))]

    def curves(self, prim, time) -> list:
        curves = UsdGeom.BasisCurves(prim)
        pts = float_rows(attr_value(curves.GetPointsAttr(), time), 3)
        counts = np.asarray(attr_value(curves.GetCurveVertexCountsAttr(), time) or [], dtype=np.int64)
        if pts is None or not len(counts) or counts.sum() > len(pts) or np.any(counts < 0) \
                or not self._finite(pts, prim, "BasisCurves"):
            return []
        if attr_value(curves.GetTypeAttr()) != "linear":
            self.diag.warn("HW-W-USD-CURVES", "cubic curves drawn as lines through their control "
                           "points", where=str(prim.GetPath()))
        periodic = attr_value(curves.GetWrapAttr()) == "periodic"
        segments = []
        start = 0
        for n in counts:
            idx = np.arange(start, start + n)
            start += n
            if n >= 2:
                segments.append(np.stack([idx[:-1], idx[1:]], axis=1))
                if periodic and n > 2:
                    segments.append(np.array([[idx[-1], idx[0]]]))
        if not segments:
            return []
        colors = self._vertex_colors(prim, time, len(pts))
        return [SourcePrimitive(positions=pts, lines=np.concatenate(segments), colors=colors,
                                material=self.material_of(prim))]

    def _finite(self, pts, prim, what: str) -> bool:
        """Whether every point is finite; else the prim is skipped, as a mesh is (the encoder's
        refusal named no prim)."""
        if np.all(np.isfinite(pts)):
            return True
        self.diag.warn("HW-W-USD-TOPOLOGY", f"{what} prim has non-finite points; skipped", where=str(prim.GetPath()))
        return False

    def _vertex_colors(self, prim, time, n: int):
        values, interp = _primvar(prim, "displayColor", time, 3)
        if values is None or interp == "constant":
            return None
        return values[:n] if interp in ("vertex", "varying") and len(values) >= n else None

    # -- implicit gprims -----------------------------------------------------------------------
    def gprim(self, prim, time) -> list:
        """Cube, Sphere, Cylinder, Cone, Capsule tessellated (trimesh.creation)."""
        sizes = _gprim_sizes(prim, time)
        if sizes is None:
            return []
        lengths = [abs(v) for k, v in sizes.items() if k != "axis"]
        if not all(np.isfinite(lengths)):
            self.diag.warn("HW-W-USD-TOPOLOGY", f"{prim.GetTypeName()} has a size that is not finite; "
                           "skipped", str(prim.GetPath()))
            return []
        # tessellated at unit size, then scaled: trimesh squares lengths and rounds them to
        # int64 when it merges vertices, which overflows long before float64 does
        unit = max(lengths) or 1.0
        vertices, faces, normals = _tessellate(prim.GetTypeName(), **{
            k: (v if k == "axis" else v / unit) for k, v in sizes.items()})
        vertices = vertices * unit
        return [SourcePrimitive(positions=vertices, triangles=faces, normals=normals,
                                material=self.material_of(prim))]


def _gprim_sizes(prim, time) -> dict | None:
    """The sizes of an implicit gprim (schema defaults where unauthored), None for other kinds."""
    kind = prim.GetTypeName()
    if kind == "Cube":
        return {"size": float(attr_value(UsdGeom.Cube(prim).GetSizeAttr(), time) or 2.0)}
    if kind == "Sphere":
        return {"radius": float(attr_value(UsdGeom.Sphere(prim).GetRadiusAttr(), time) or 1.0)}
    schema = {"Cylinder": UsdGeom.Cylinder, "Cone": UsdGeom.Cone, "Capsule": UsdGeom.Capsule}.get(kind)
    if schema is None:
        return None
    g = schema(prim)
    return {"radius": float(attr_value(g.GetRadiusAttr(), time) or 1.0),
            "height": float(attr_value(g.GetHeightAttr(), time) or 2.0),
            "axis": str(attr_value(g.GetAxisAttr()) or "Z")}


def _tessellate(kind: str, size=2.0, radius=1.0, height=2.0, axis="Z"):
    import trimesh
    if kind == "Cube":
        mesh = trimesh.creation.box(extents=(size, size, size))
        mesh = mesh.copy()
        mesh.unmerge_vertices()  # hard edges: one normal per face corner
        normals = np.repeat(mesh.face_normals, 3, axis=0)
        return np.asarray(mesh.vertices), np.asarray(mesh.faces, dtype=np.int64), normals
    if kind == "Sphere":
        mesh = trimesh.creation.uv_sphere(radius=radius, count=(GPRIM_SECTIONS // 2, GPRIM_SECTIONS))
        return np.asarray(mesh.vertices), np.asarray(mesh.faces, np.int64), np.asarray(mesh.vertex_normals)
    if kind == "Cylinder":
        mesh = trimesh.creation.cylinder(radius=radius, height=height, sections=GPRIM_SECTIONS)
    elif kind == "Cone":
        mesh = trimesh.creation.cone(radius=radius, height=height, sections=GPRIM_SECTIONS)
        mesh.apply_translation((0, 0, -height / 2))  # USD cones are centred on the origin
    else:
        mesh = trimesh.creation.capsule(height=height, radius=radius, count=(GPRIM_SECTIONS, GPRIM_SECTIONS))
    vertices = np.asarray(mesh.vertices)
    normals = np.asarray(mesh.vertex_normals)
    if axis == "X":  # trimesh builds along Z; rotate Z -> X (a cyclic permutation keeps handedness)
        vertices, normals = vertices[:, [2, 0, 1]], normals[:, [2, 0, 1]]
    elif axis == "Y":
        vertices, normals = vertices[:, [1, 2, 0]], normals[:, [1, 2, 0]]
    return vertices, np.asarray(mesh.faces, np.int64), normals


def _reversed_corners(counts: np.ndarray) -> np.ndarray:
    """Corner order that reverses each face (first corner kept): [0, n-1, ..., 1] per face."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    local = np.arange(counts.sum()) - np.repeat(starts, counts)
    flipped = np.where(local == 0, 0, np.repeat(counts, counts) - local)
    return np.repeat(starts, counts) + flipped


def _merge_corners(indices: np.ndarray, attrs: list):
    """Vertices = distinct (point, attribute values) corners.

    Returns (vertex of each corner, point of each vertex, per-vertex attrs).
    """
    present = [a for a in attrs if a is not None]
    if not present:
        points, vertex_of_corner = np.unique(indices, return_inverse=True)
        return vertex_of_corner.reshape(-1), points, [None] * len(attrs)
    key = np.concatenate([indices[:, None].astype(np.float64)] + present, axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    vertex_of_corner = rank[inverse.reshape(-1)]
    first = first[order]
    return vertex_of_corner, indices[first], [None if a is None else a[first] for a in attrs]

