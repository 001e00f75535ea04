"""Plain triangle meshes (.ply, .stl, .off) importer: `read(path, options, diag) -> Scene`.

Read with trimesh (`process=False`, so vertices, order and per-vertex
attributes stay as the file has them).  The result is one Geom (triangles, or
points for a PLY without faces) under a Group named after the file, under an
HRoot.  Mapping:

- Units: these formats have none.  Coordinates are taken as metres (as the OBJ
  importer does) and the Group scales them by 100 to centimetres (spec 4.1);
  the geometry itself stays in file units.
- Normals: PLY `nx ny nz` vertex normals are kept; otherwise smooth per-vertex
  normals (area-weighted face normals) are computed and an info issue says so.
  STL facet normals are per face, so STL gets computed smooth normals too.
- STL is a triangle soup by definition: corners with exactly equal positions
  are merged (nothing the file distinguishes is lost), so vertices can be shared.
- PLY vertex colors (RGB/RGBA) are kept; face colors are dropped with a warning.
- Quantization from `options.position_bits`, `normal_bits`, `color_bits`.
- A file trimesh cannot read, or one without geometry, is a one-line FormatError.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import FormatError, LimitError
from ..model import GenOri, Group, HRoot, Scene

METRES_TO_CENTIMETRES = 100.0


def read(path: Path, options, diag: Diagnostics) -> Scene:
    """Import one .ply/.stl/.off file (see the module docstring for the mapping)."""
    path = Path(path)
    kind = path.suffix.lower().lstrip(".")
    mesh = _load(path, kind)
    positions = np.asarray(mesh.vertices, dtype=np.float64).reshape(-1, 3)
    if positions.shape[0] > options.limits.max_vertices:
        raise LimitError(f"{positions.shape[0]} vertices exceed the limit of {options.limits.max_vertices}",
                         code="HW-E-LIMIT-VERTICES", file=str(path))
    if positions.shape[0] == 0:
        raise FormatError("file holds no vertices", code="HW-E-MESH-EMPTY", file=str(path))
    if not np.isfinite(positions).all():
        raise FormatError("vertex coordinates contain NaN or infinity", code="HW-E-MESH-VALUE",
                          file=str(path))
    faces = getattr(mesh, "faces", None)
    faces = None if faces is None else np.asarray(faces, dtype=np.int64).reshape(-1, 3)

    from ..compress.geom import make_geom
    bits = dict(position_bits=options.position_bits, normal_bits=options.normal_bits,
                color_bits=options.color_bits)
    colors = _vertex_colors(mesh, positions.shape[0], path, diag)
    if faces is None or faces.shape[0] == 0:
        geom = make_geom(positions, None, points=np.arange(positions.shape[0]), colors=colors,
                         name=path.stem, **bits)
        diag.info("HW-I-MESH-POINTS", f"'{path.name}' has no faces: imported its {positions.shape[0]} "
                  "vertices as a point buffer", where=path.name)
    else:
        if kind == "stl":
            positions, faces = _merge_equal_positions(positions, faces)
        if faces.min() < 0 or faces.max() >= positions.shape[0]:
            raise FormatError("face index out of range", code="HW-E-MESH-INDEX", file=str(path))
        normals = _file_normals(mesh, path, kind, positions.shape[0])
        if normals is None:
            normals = _smooth_normals(positions, faces)
            diag.info("HW-I-NORMALS-COMPUTED", f"'{path.name}' has no vertex normals: computed smooth "
                      "per-vertex normals (area-weighted)", where=path.name)
        if colors is not None and kind == "stl":
            colors = None
        geom = make_geom(positions, faces, normals=normals, colors=colors, name=path.stem, **bits)
    group = Group(name=path.stem, transform=GenOri(scale=METRES_TO_CENTIMETRES), children=[geom])
    return Scene(roots=[HRoot(name=path.stem, children=[group])])


def _load(path: Path, kind: str):
    import logging

    import trimesh
    # trimesh logs what it skips ("unable to convert colors!"); with no handler Python's
    # last-resort handler would print it to stderr beside hwtool's own one-line messages
    logging.getLogger("trimesh").addHandler(logging.NullHandler())
    try:
        with open(path, "rb") as handle:
            mesh = trimesh.load(handle, file_type=kind, process=False, force=None)
    except OSError as exc:
        from ..errors import HwIOError
        raise HwIOError(f"cannot read: {exc.strerror or exc}", code="HW-E-IO-READ", file=str(path)) from None
    except Exception as exc:  # trimesh raises many kinds on malformed input
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise FormatError(f"not a readable {kind.upper()} mesh: {message[:200]}",
                          code="HW-E-MESH-FORMAT", file=str(path)) from None
    if isinstance(mesh, trimesh.Scene):
        geometries = [g for g in mesh.geometry.values() if hasattr(g, "vertices")]
        if len(geometries) != 1:
            raise FormatError(f"expected one mesh, found {len(geometries)}", code="HW-E-MESH-FORMAT",
                              file=str(path))
        mesh = geometries[0]
    if not hasattr(mesh, "vertices"):
        raise FormatError("file holds no mesh", code="HW-E-MESH-EMPTY", file=str(path))
    return mesh


def _file_normals(mesh, path: Path, kind: str, nverts: int):
    """Vertex normals stored in the file (PLY nx/ny/nz only), else None."""
    if kind != "ply":
        return None
    try:
        with open(path, "rb") as handle:
            head = handle.read(4096)
    except OSError:
        return None
    header = head.split(b"end_header")[0]
    if b"property float nx" not in header and b"property double nx" not in header \
            and b"property float32 nx" not in header:
        return None
    normals = np.asarray(mesh.vertex_normals, dtype=np.float64)
    return normals if normals.shape == (nverts, 3) and np.isfinite(normals).all() else None


def _vertex_colors(mesh, nverts: int, path: Path, diag: Diagnostics):
    visual = getattr(mesh, "visual", None)
    kind = getattr(visual, "kind", None)
    if kind == "vertex":
        colors = np.asarray(visual.vertex_colors, dtype=np.float64)[:nverts] / 255.0
        if colors.shape[0] != nverts:
            return None
        if colors.shape[1] == 4 and np.all(colors[:, 3] >= 1.0):
            colors = colors[:, :3]
        return colors
    if kind == "face":
        diag.warn("HW-W-FACE-COLORS", f"dropped the face colors of '{path.name}' (compressed geometry "
                  "carries per-vertex colors)", where=path.name)
    return None


def _merge_equal_positions(positions, faces):
    """Merge vertices whose positions are exactly equal (STL corners)."""
    unique, inverse = np.unique(positions, axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)[faces]


def _smooth_normals(positions, faces):
    """Area-weighted vertex normals; isolated or degenerate vertices get +z."""
    a, b, c = (positions[faces[:, k]] for k in range(3))
    face_normals = np.cross(b - a, c - a)
    normals = np.zeros_like(positions)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    length = np.linalg.norm(normals, axis=1)
    bad = length <= 0
    normals[bad] = (0.0, 0.0, 1.0)
    length[bad] = 1.0
    return normals / length[:, None]
