"""OBJ/MTL importer: parsing and the mapping to the format-neutral SourceScene.

Expected triangle counts are the CATALOG.md numbers of shared/fixtures (trimesh
fan-triangulates; for the simple polygons of these files a correct
triangulation has the same count, n - 2 per n-gon).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.errors import FormatError
from hwtool.importers.obj import to_source
from hwtool.importers.obj_parse import decode_text, parse_obj
from hwtool.options import ConvertOptions

OBJ = Path(__file__).resolve().parents[2] / "fixtures" / "obj"

# path under fixtures/obj -> triangles (CATALOG.md)
CATALOG_TRIANGLES = {
    "assimp/concave_polygon/concave_polygon.obj": 64,
    "assimp/cube_usemtl/cube_usemtl.obj": 12,
    "assimp/cube_with_vertexcolors/cube_with_vertexcolors.obj": 12,
    "assimp/spider/spider.obj": 1368,
    "assimp/testline/testline.obj": 0,
    "assimp/testmixed/testmixed.obj": 12,
    "assimp/testpoints/testpoints.obj": 0,
    "common-3d-test-models/spot/spot_quadrangulated.obj": 5856,
    "tinyobjloader/catmark_torus_creases0/catmark_torus_creases0.obj": 64,
    "tinyobjloader/cornell_box/cornell_box.obj": 36,
    "tinyobjloader/cornell_box_multimaterial/cornell_box_multimaterial.obj": 36,
    "tinyobjloader/cube-vertexcol/cube-vertexcol.obj": 12,
    "tinyobjloader/cube/cube.obj": 12,
    "tinyobjloader/smoothing-group-two-squares/smoothing-group-two-squares.obj": 3,
    "trimesh/box/box.obj": 12,
    "trimesh/cubevt/cubevt.obj": 12,
    "trimesh/fuze/fuze.obj": 1000,
    "trimesh/groups/groups.obj": 2308,
    "trimesh/negative_indices/negative_indices.obj": 12,
    "trimesh/polygonfaces/polygonfaces.obj": 3,
    "trimesh/quadknot/quadknot.obj": 2880,
    "trimesh/textured_tetrahedron/textured_tetrahedron.obj": 4,
    "trimesh/two_objects/two_objects.obj": 16,
}


def load(path: Path, **options):
    diag = Diagnostics(echo=False)
    data = parse_obj(decode_text(path.read_bytes()), diag, 10**8)
    return to_source(data, path, ConvertOptions(**options), diag), diag


def load_text(tmp_path: Path, text: str | bytes, name: str = "t.obj", **options):
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return load(path, **options)


def nodes(src):
    out, stack = [], list(reversed(src.roots))
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(reversed(n.children))
    return out


def primitives(src, kind="triangles"):
    return [p for n in nodes(src) if n.mesh for p in n.mesh.primitives if getattr(p, kind) is not None]


def triangle_count(src) -> int:
    return sum(len(p.triangles) for p in primitives(src))


def codes(diag):
    return {i.code for i in diag.issues}


@pytest.mark.parametrize("name", sorted(CATALOG_TRIANGLES))
def test_fixture_triangle_counts_match_catalog(name):
    src, diag = load(OBJ / name)
    assert triangle_count(src) == CATALOG_TRIANGLES[name]
    for p in primitives(src):
        assert p.triangles.min() >= 0 and p.triangles.max() < len(p.positions)
        assert np.all(np.isfinite(p.positions))
    assert not diag.errors


def test_objects_and_groups_become_the_hierarchy():
    src, _ = load(OBJ / "trimesh/two_objects/two_objects.obj")
    assert [n.name for n in src.roots] == ["cube", "tetra"]
    assert [sum(len(p.triangles) for p in n.mesh.primitives) for n in src.roots] == [12, 4]
    spider, _ = load(OBJ / "assimp/spider/spider.obj")
    names = [n.name for n in spider.roots]
    assert len(names) == 19 and names[:3] == ["HLeib01", "OK", "Bein1Li"]
    groups, _ = load(OBJ / "trimesh/groups/groups.obj")
    # 14 `g` groups, then `o something!` whose faces follow it (a group of no `g`)
    assert [n.name for n in groups.roots] == [f"mmGroup{i}" for i in range(1, 15)] + ["something!"]
    assert sum(len(p.triangles) for p in groups.roots[-1].mesh.primitives) == 7


def test_group_with_several_names_and_utf8(tmp_path):
    src, _ = load_text(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\no Würfel\ng a b\nf 1 2 3\n")
    assert src.roots[0].name == "Würfel"
    assert src.roots[0].children[0].name == "a b"


def test_materials_from_mtl_and_usemtl_per_primitive():
    src, diag = load(OBJ / "tinyobjloader/cornell_box/cornell_box.obj")
    by_name = {m.name: m for m in src.materials}
    assert by_name["red"].base_color[:3] == (1.0, 0.0, 0.0)
    assert by_name["green"].base_color[:3] == (0.0, 1.0, 0.0)
    used = {src.materials[p.material].name for p in primitives(src)}
    assert {"white", "red", "green", "light"} <= used
    assert not diag.warnings


def test_material_used_but_undefined_warns():
    src, diag = load(OBJ / "assimp/cube_usemtl/cube_usemtl.obj")
    assert "HW-W-OBJ-MATERIAL-MISSING" in codes(diag)
    assert sorted(m.name for m in src.materials) == ["mtl", "mtl2", "mtl3"]
    # 12 faces in 3 materials -> 3 primitives of one node
    assert sorted(len(p.triangles) for p in primitives(src)) == [2, 4, 6]


def test_missing_mtllib_is_a_warning_not_an_error():
    src, diag = load(OBJ / "trimesh/polygonfaces/polygonfaces.obj")
    assert "HW-W-OBJ-MTL" in codes(diag)
    assert triangle_count(src) == 3


def test_broken_mtl_is_a_warning(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 1 x 0\n")
    src, diag = load_text(tmp_path, "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    assert "HW-W-OBJ-MTL" in codes(diag)
    assert triangle_count(src) == 1


def test_textures_keep_the_original_image_bytes():
    src, diag = load(OBJ / "assimp/spider/spider.obj")
    assert not [i for i in diag.warnings if i.code == "HW-W-OBJ-TEXTURE"]
    files = {t.name: t for t in src.textures}
    assert files["SpiderTex.jpg"].data == (OBJ / "assimp/spider/SpiderTex.jpg").read_bytes()
    assert files["SpiderTex.jpg"].mime_type == "image/jpeg"
    textured = [m for m in src.materials if m.texture is not None]
    assert src.textures[textured[0].texture].name.endswith(".jpg")
    # the textured primitives carry texture coordinates
    assert all(p.texcoords is not None for p in primitives(src))


def test_references_stay_inside_the_input_folder(tmp_path):
    outside = tmp_path / "outside.mtl"
    outside.write_text("newmtl a\nKd 0 0 1\n")
    inner = tmp_path / "in"
    inner.mkdir()
    text = "mtllib ../outside.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n"
    src, diag = load_text(inner, text)
    assert "HW-W-OBJ-MTL" in codes(diag)
    assert src.materials[0].base_color[:3] != (0.0, 0.0, 1.0)
    src, diag = load_text(inner, text, allow_external=True)
    assert src.materials[0].base_color[:3] == (0.0, 0.0, 1.0)
    assert "HW-W-OBJ-MTL" not in codes(diag)


def test_negative_indices_equal_positive_ones(tmp_path):
    rel, _ = load(OBJ / "trimesh/negative_indices/negative_indices.obj")
    text = "\n".join(["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "f -4 -3 -2 -1", "f 1 3 4"])
    src, _ = load_text(tmp_path, text)
    tri = primitives(src)[0]
    assert triangle_count(rel) == 12
    assert tri.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 2, 3]]


def test_vertex_colors_and_w_components(tmp_path):
    src, _ = load(OBJ / "assimp/cube_with_vertexcolors/cube_with_vertexcolors.obj")
    p = primitives(src)[0]
    assert p.colors is not None and p.colors.shape == (len(p.positions), 3)
    assert np.all((p.colors >= 0) & (p.colors <= 1)) and len(np.unique(p.colors, axis=0)) > 1
    src, _ = load_text(tmp_path, "v 1 2 3 0.5\nv 4 5 6 2\nv 7 8 10 1\nvt 0.25 0.75 1\nf 1/1 2/1 3/1\n")
    p = primitives(src)[0]
    assert p.positions.tolist() == [[1, 2, 3], [4, 5, 6], [7, 8, 10]]
    assert p.texcoords[0].tolist() == [0.25, 0.75]  # v up kept (SourceScene's convention)


def test_lines_and_points():
    src, _ = load(OBJ / "assimp/testline/testline.obj")
    lines = primitives(src, "lines")
    assert len(lines) == 1 and len(lines[0].lines) == 18  # 6 polylines of 4 vertices
    src, _ = load(OBJ / "assimp/testpoints/testpoints.obj")
    pts = primitives(src, "points")
    assert len(pts) == 1 and len(pts[0].positions) == 8  # 24 point refs to 8 vertices
    src, _ = load(OBJ / "assimp/testmixed/testmixed.obj")
    assert triangle_count(src) == 12
    assert len(primitives(src, "lines")[0].lines) == 18
    assert len(primitives(src, "points")[0].points) == 8


def _areas(p):
    a = p.positions[p.triangles[:, 1]] - p.positions[p.triangles[:, 0]]
    b = p.positions[p.triangles[:, 2]] - p.positions[p.triangles[:, 0]]
    return np.cross(a, b)


def test_concave_polygon_is_ear_clipped(tmp_path):
    # an L-shaped hexagon: a fan from corner 3 (the reflex one's neighbour) leaves the outline
    text = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 3 4 5 6 1 2\n"
    src, _ = load_text(tmp_path, text)
    p = primitives(src)[0]
    z = _areas(p)[:, 2] / 2
    assert len(z) == 4 and np.all(z > 0) and z.sum() == pytest.approx(3.0)
    # the assimp file: one 66-corner concave face; no triangle flips, area is the polygon's
    src, _ = load(OBJ / "assimp/concave_polygon/concave_polygon.obj")
    p = primitives(src)[0]
    cross = _areas(p)
    normal = cross.sum(axis=0)
    normal /= np.linalg.norm(normal)
    assert np.all(cross @ normal > -1e-9)


def test_whitespace_oddities(tmp_path):
    text = ("\ufeff# bom, tabs, CRLF, continuation, no trailing newline\r\n"
            "v\t0 0 0 \r\nv  1   0\t0\r\nv 0 1 \\\r\n 0\r\n\r\ng  spaced   name  \r\nf 1 2 3")
    src, diag = load_text(tmp_path, text)
    assert triangle_count(src) == 1 and not diag.warnings
    assert src.roots[0].name == "spaced name"
    assert primitives(src)[0].positions[2].tolist() == [0, 1, 0]


def test_latin1_and_utf16_text():
    assert decode_text("g Würfel".encode("utf-16")) == "g Würfel"
    assert decode_text("g W\xfcrfel".encode("latin-1")) == "g Würfel"


def test_units_default_metres_and_option():
    src, _ = load(OBJ / "tinyobjloader/cube/cube.obj")
    assert src.meters_per_unit == 1.0 and src.up_axis == "Y"
    src, _ = load(OBJ / "tinyobjloader/cube/cube.obj", obj_meters_per_unit=0.01)
    assert src.meters_per_unit == 0.01


def test_missing_normal_indices_drop_normals_with_a_warning():
    src, diag = load(OBJ / "tinyobjloader/catmark_torus_creases0/catmark_torus_creases0.obj")
    assert "HW-W-OBJ-INDEX" in codes(diag)
    assert all(p.normals is None for p in primitives(src))
    assert all(p.texcoords is not None for p in primitives(src))


def test_hard_edges_split_vertices():
    src, _ = load(OBJ / "trimesh/box/box.obj")
    tri = primitives(src)
    # 8 positions, but corners differ in normal/uv: 24 distinct vertices in all
    assert sum(len(p.positions) for p in tri) == 24
    assert all(p.normals is not None for p in tri)


@pytest.mark.parametrize("text, where", [
    ("v 0 0 0\nv 1 x 0\n", "2:1"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "4:1"),
    ("v 0 0 0\nf 0 1 1\n", "2:1"),
    ("v 0 0 0\nf -2 1 1\n", "2:1"),
    ("v 0 0\n", "1:1"),
    ("v 0 0 0\nf 1/1/1/1 1 1\n", "2:1"),
    ("v 0 0 0\nl 1 5\n", "2:1"),
    ("v nan 0 0\nv 0 0 0\nv 1 1 1\nf 1 2 3\n", "1:1"),
])
def test_malformed_obj_is_one_formaterror_with_a_location(tmp_path, text, where):
    with pytest.raises(FormatError) as info:
        load_text(tmp_path, text)
    assert info.value.where == where
    assert "\n" not in info.value.one_line()


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_TOKENS = st.sampled_from(["v", "vt", "vn", "f", "l", "p", "o", "g", "usemtl", "mtllib", "s", "#",
                           "1", "-1", "0", "2/1", "1//1", "3/2/1", "-2/-1", "0.5", "1e309", "nan",
                           "x", "/", "//", "\\", "\t", "é", "1/1/1/1"])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.lists(_TOKENS, min_size=1, max_size=6).map(" ".join), max_size=25))
def test_random_statements_parse_or_fail_with_a_formaterror(tmp_path, lines):
    try:
        src, _ = load_text(tmp_path, "\n".join(lines))
    except FormatError as exc:
        assert "\n" not in exc.one_line()
        return
    for p in primitives(src):
        assert p.triangles.max(initial=-1) < len(p.positions)
        for arr in (p.positions, p.normals, p.texcoords, p.colors):
            assert arr is None or np.all(np.isfinite(arr))


def test_normals_are_unit_length_and_zero_ones_repaired(tmp_path):
    src, _ = load_text(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 2\nf 1//1 2//1 3//1\n")
    assert np.allclose(primitives(src)[0].normals, [0, 0, 1])
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nvn 1 0 0\nf 1//1 2//2 3//2\n"
    src, diag = load_text(tmp_path, text)
    normals = primitives(src)[0].normals
    assert np.allclose(normals[0], [0, 0, 1])  # from the face around it
    assert np.allclose(normals[1:], [1, 0, 0])  # the good ones are kept
    assert "HW-W-OBJ-NORMALS" in codes(diag)


def test_mtllib_with_several_files(tmp_path):
    (tmp_path / "a.mtl").write_text("newmtl a\nKd 1 0 0\n")
    (tmp_path / "b.mtl").write_text("newmtl b\nKd 0 1 0\n")
    body = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 3 2\n"
    src, diag = load_text(tmp_path, "mtllib a.mtl b.mtl\n" + body)
    assert {m.name: m.base_color[:3] for m in src.materials} == {"a": (1, 0, 0), "b": (0, 1, 0)}
    assert not diag.warnings
    src, diag = load_text(tmp_path, "mtllib a.mtl missing.mtl\n" + body)
    warned = [i.message for i in diag.warnings if i.code == "HW-W-OBJ-MTL"]
    assert len(warned) == 1 and "missing.mtl" in warned[0]


def test_convex_and_concave_ngons_in_one_file(tmp_path):
    hexagon = [(np.cos(a), np.sin(a)) for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
    ell = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    lines = [f"v {x} {y} 0" for x, y in hexagon + ell]
    lines += ["f 1 2 3 4 5 6", "f 10 11 12 7 8 9"]  # the L starts at its reflex neighbour
    src, _ = load_text(tmp_path, "\n".join(lines))
    p = primitives(src)[0]
    z = _areas(p)[:, 2] / 2
    assert len(z) == 8 and np.all(z > 0)
    assert z[:4].sum() == pytest.approx(3 * np.sqrt(3) / 2) and z[4:].sum() == pytest.approx(3.0)


@pytest.mark.parametrize("seed", range(3))
def test_mutated_obj_bytes_read_or_fail_with_one_line(tmp_path, seed):
    """Cut, overwritten and spliced copies of fixtures (and their .mtl): FormatError or a scene."""
    import random
    import shutil

    rng = random.Random(seed)
    names = ["trimesh/box/box.obj", "tinyobjloader/cornell_box/cornell_box.obj",
             "assimp/testmixed/testmixed.obj", "trimesh/negative_indices/negative_indices.obj"]
    for k in range(30):
        name = rng.choice(names)
        folder = tmp_path / f"case{k}"
        shutil.copytree((OBJ / name).parent, folder)
        target = rng.choice(sorted(folder.glob("*.obj")) + sorted(folder.glob("*.mtl")))
        data = bytearray(target.read_bytes())
        op = rng.choice(["cut", "flip", "splice"])
        if op == "cut":
            data = data[:rng.randrange(len(data))]
        elif op == "flip":
            for _ in range(rng.randint(1, 8)):
                data[rng.randrange(len(data))] = rng.randrange(256)
        else:
            i, j = rng.randrange(len(data)), rng.randrange(len(data))
            data = data[:i] + data[j:j + 40] + data[i:]
        target.write_bytes(bytes(data))
        try:
            src, _ = load(folder / Path(name).name)
        except FormatError as exc:
            assert "\n" not in exc.one_line()
            continue
        for p in primitives(src):
            assert p.triangles.max(initial=-1) < len(p.positions)


@pytest.mark.parametrize("name", [
    "trimesh/box/box.obj", "trimesh/negative_indices/negative_indices.obj",
    "trimesh/groups/groups.obj", "trimesh/fuze/fuze.obj", "trimesh/two_objects/two_objects.obj",
    "assimp/spider/spider.obj",
    "common-3d-test-models/spot/spot_quadrangulated.obj", "assimp/cube_usemtl/cube_usemtl.obj",
])
def test_surface_matches_trimesh(name):
    """Independent check of indices, relative indices and grouping: the same surface area
    and bounds as trimesh's loader (for these convex faces any triangulation has that area)."""
    import trimesh

    ref = trimesh.load(OBJ / name, force="mesh", process=False)
    src, _ = load(OBJ / name)
    area, lo, hi = 0.0, np.full(3, np.inf), np.full(3, -np.inf)
    for p in primitives(src):
        area += float(np.linalg.norm(_areas(p), axis=1).sum()) / 2
        used = p.positions[np.unique(p.triangles)]
        lo, hi = np.minimum(lo, used.min(0)), np.maximum(hi, used.max(0))
    assert area == pytest.approx(float(ref.area), rel=1e-9)
    assert np.allclose(lo, ref.bounds[0]) and np.allclose(hi, ref.bounds[1])


def test_relative_indices_per_object_cornell_light():
    """trimesh 5.2.4 gets this wrong (its light, red and green walls all come out with the
    same area); the light is the 130 x 105 quad its four `v` lines say."""
    src, _ = load(OBJ / "tinyobjloader/cornell_box/cornell_box.obj")
    light = next(n for n in src.roots if n.name == "light").mesh.primitives[0]
    assert np.linalg.norm(_areas(light), axis=1).sum() / 2 == pytest.approx(130 * 105)
    assert np.ptp(light.positions, axis=0).tolist() == pytest.approx([130, 0, 105])
