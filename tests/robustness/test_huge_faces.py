"""Very large polygons (OBJ faces, USD meshes) cost memory in proportion to their corners, a little
per corner: the triangulation writes each face's n - 2 triangles straight into the result and tests
convexity a run of corners at a time (polygons.py), and the OBJ parser converts pending face corners
to integers every `FLUSH_CORNERS` instead of holding a Python string per corner (obj_parse.py).

Bounds are measured with tracemalloc (allocations, not time); before these changes the same inputs
took about 154 bytes per corner in `triangulate` and 250 in the OBJ parse and mapping.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.errors import FormatError
from hwtool.importers import obj, obj_parse, polygons
from hwtool.options import ConvertOptions


def _ring(n: int, z: float = 0.0, star: bool = False) -> np.ndarray:
    """n corners counter-clockwise about +Z; `star`: every other corner pulled in (concave)."""
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = np.where(np.arange(n) % 2 == 1, 7.0, 10.0) if star else np.full(n, 10.0)
    return np.stack([r * np.cos(ang), r * np.sin(ang), np.full(n, z)], axis=1)


def _peak(fn):
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    try:
        result = fn()
        return result, tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def _areas_and_turns(tris: np.ndarray, pos: np.ndarray):
    a, b, c = (pos[tris[:, k]] for k in range(3))
    cross = np.cross(b - a, c - a)
    return 0.5 * np.linalg.norm(cross, axis=1), cross[:, 2]


def test_every_face_kind_gives_its_triangles_in_face_order():
    """Triangles, quads (one concave), convex and concave n-gons, a concave one past the ear-clipping
    bound and a convex one past CHUNK_CORNERS: each face's n - 2 triangles use only its own corners,
    in face order, front faces kept (+Z), and (simple polygons) cover exactly its area."""
    faces = [_ring(3), np.array([[0, 0, 0], [4, 0, 0], [1, 1, 0], [0, 4, 0]], float), _ring(4),
             _ring(7), _ring(12, star=True), _ring(polygons.EAR_CLIP_MAX_CORNERS + 2, star=True),
             _ring(polygons.CHUNK_CORNERS + 5), _ring(3)]
    sizes = np.array([len(f) for f in faces])
    pos = np.concatenate(faces)
    tris = polygons.triangulate(sizes, pos)
    assert len(tris) == int((sizes - 2).sum())
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    row = 0
    for k, (face, start) in enumerate(zip(faces, starts)):
        mine = tris[row:row + len(face) - 2]
        row += len(face) - 2
        assert mine.min() >= start and mine.max() < start + len(face), k
        areas, turns = _areas_and_turns(mine, pos)
        x, y = face[:, 0], face[:, 1]
        polygon_area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        if k == 5:   # past the ear-clipping bound: fanned (module docstring), winding still kept
            assert np.array_equal(mine, start + np.stack([np.zeros(len(face) - 2, int), np.arange(1, len(face) - 1),
                                                          np.arange(2, len(face))], 1))
            continue
        assert np.all(turns > -1e-9), k
        assert areas.sum() == pytest.approx(polygon_area, rel=1e-9), k


def test_triangulating_a_huge_face_costs_little_beyond_the_result():
    n = 300_000
    pos = np.concatenate([_ring(n), _ring(n, 1.0, star=True)])
    tris, peak = _peak(lambda: polygons.triangulate(np.array([n, n]), pos))
    assert tris.shape == (2 * (n - 2), 3)
    # beyond the result: runs of CHUNK_CORNERS corners (about 11 MB whatever the face size; the
    # whole-face temporaries were ~130 bytes per corner, 78 MB here)
    extra = peak - tris.nbytes
    assert extra < 200 * polygons.CHUNK_CORNERS + 2 * 2 * n, f"{extra / 1e6:.1f} MB beyond the result"


def _huge_obj(path, corners: int, faces: int, vertices: int = 1000) -> None:
    ring = _ring(vertices)
    with open(path, "w") as out:
        out.write("o big\n" + "".join(f"v {x:.6f} {y:.6f} {z:g}\n" for x, y, z in ring))
        for f in range(faces):
            out.write("f " + " ".join(str(i % vertices + 1) for i in range(f, f + corners)) + "\n")


def test_obj_faces_past_the_flush_size_resolve_as_written(tmp_path):
    """Faces converted while parsing (every FLUSH_CORNERS) give the same corners, with relative
    indices resolved at their own face and an error still at its own line."""
    path = tmp_path / "big.obj"
    n = obj_parse.FLUSH_CORNERS + 7
    _huge_obj(path, n, 2)
    with open(path, "a") as out:
        out.write("v 0 0 1\nf -1 -2 -3\n")     # relative to the 1001 vertices defined by then
    data = obj_parse.parse_obj(obj_parse.decode_text(path.read_bytes()), Diagnostics(echo=False), 10**8)
    (bucket,) = data.buckets
    want = np.concatenate([np.arange(f, f + n) % 1000 for f in range(2)] + [np.array([1000, 999, 998])])
    assert np.array_equal(bucket.corners[:, 0], want) and np.all(bucket.corners[:, 1:] == -1)
    with open(path, "a") as out:
        out.write("f 1 0 2\n")
    with pytest.raises(FormatError) as info:
        obj_parse.parse_obj(obj_parse.decode_text(path.read_bytes()), Diagnostics(echo=False), 10**8)
    assert info.value.code == "HW-E-OBJ-INDEX" and "at 1006:1" in str(info.value)


def test_obj_huge_faces_cost_little_per_corner(tmp_path):
    """Parse and mapping to the SourceScene of three 300,000-corner faces (vertices few)."""
    path = tmp_path / "huge.obj"
    corners = 300_000
    _huge_obj(path, corners, 3)
    text = obj_parse.decode_text(path.read_bytes())
    diag, options = Diagnostics(echo=False), ConvertOptions()

    def run():
        data = obj_parse.parse_obj(text, diag, 10**8)
        return obj.to_source(data, path, options, diag)

    source, peak = _peak(run)
    (prim,) = source.roots[0].mesh.primitives
    assert len(prim.triangles) == 3 * (corners - 2)
    assert peak < 130 * 3 * corners, f"{peak / (3 * corners):.0f} bytes per corner"   # was ~250
