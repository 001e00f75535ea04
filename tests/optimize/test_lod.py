"""LOD chains: simplification, measured error, spec 7.13 distances, scene rewriting, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from hwtool.compress.geom import decode_geom, make_geom
from hwtool.diagnostics import Diagnostics
from hwtool.model import LOD, GenOri, Geom, Group, HRoot, Instance, Prototype, Scene
from hwtool.model import animation as anim
from hwtool.optimize.lod import build_lods
from hwtool.optimize.lodchain import (REFERENCE, Level, chain_by_error, chain_by_fractions, drop_dominated,
                                      switch_distances)
from hwtool.optimize.meshdistance import hausdorff, point_triangle_distance
from hwtool.optimize.simplify import simplify, weld
from hwtool.options import ConvertOptions

from exporters.scenes import sphere


def grid(n=20, z=0.0):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    p = np.c_[x.ravel(), y.ravel(), np.full(n * n, z)]
    tris = []
    for i in range(n - 1):
        for j in range(n - 1):
            a = i * n + j
            tris += [(a, a + 1, a + n + 1), (a, a + n + 1, a + n)]
    return p, np.array(tris)


def test_point_triangle_distance_regions():
    a, b, c = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    cases = {(0.2, 0.2, 3.0): 3.0,          # above the face
             (-1.0, -1.0, 0.0): math.sqrt(2),  # vertex a region
             (0.5, -2.0, 0.0): 2.0,         # edge ab region
             (1.0, 1.0, 0.0): math.sqrt(0.5)}  # edge bc region
    for p, expected in cases.items():
        assert point_triangle_distance(np.array([p]), a, b, c)[0] == pytest.approx(expected)


def test_hausdorff_of_offset_planes_is_the_offset():
    p0, t0 = grid(12, 0.0)
    p1, t1 = grid(7, 0.125)
    assert hausdorff(p0, t0, p1, t1) == pytest.approx(0.125, rel=1e-3)  # sampled: an upper bound
    assert hausdorff(p0, t0, p0, t0) == pytest.approx(0.0, abs=1e-12)


def test_simplify_keeps_the_fraction_and_attributes():
    p, t, n = sphere(radius=10.0, rings=24, segments=32)
    s = simplify(p, t, 0.25)
    assert abs(len(s.triangles) - 0.25 * len(t)) <= 0.05 * len(t)
    assert s.triangles.max() < len(s.positions)
    carried = s.take(n)
    # every surviving vertex keeps its own normal, which still points outwards
    assert np.all(np.einsum("ij,ij->i", carried, s.positions) > 0)
    full = simplify(p, t, 1.0)
    assert full.triangles is t or np.array_equal(full.triangles, t)


def welded_sphere():
    p, t, n = sphere(radius=10.0, rings=24, segments=32)
    return weld(p, t, n)


def test_weld_merges_only_true_duplicates():
    p, t, n = sphere(radius=10.0, rings=8, segments=8)
    wp, wt, wn = weld(p, t, n)
    assert len(wp) == 8 * 7 + 2          # one vertex per pole, the seam closed
    assert np.allclose(wp[wt], p[t]) and np.allclose(wn, wp / 10.0)
    split = n.copy()
    split[0] = -split[0]                   # a different normal keeps a vertex apart
    assert len(weld(p, t, split)[0]) == len(wp) + 1


def test_chain_by_fractions_orders_levels_and_errors():
    p, t, _ = welded_sphere()
    levels = chain_by_fractions(p, t, [1.0, 0.5, 0.25, 0.1])
    assert [lv.fraction for lv in levels] == [1.0, 0.5, 0.25, 0.1]
    counts = [lv.triangles for lv in levels]
    assert counts == sorted(counts, reverse=True) and counts[0] == len(t)
    errors = [lv.error for lv in levels]
    assert errors[0] == 0.0 and all(e > 0 for e in errors[1:])
    assert errors[-1] > errors[1]
    assert errors[-1] < 0.2 * 10.0  # a tenth of the triangles still looks like the sphere


def test_chain_by_error_respects_each_target():
    p, t, _ = welded_sphere()
    diag = float(np.linalg.norm(p.max(0) - p.min(0)))
    target = 0.005 * diag
    levels = chain_by_error(p, t, target)
    assert levels[0].fraction == 1.0 and len(levels) >= 3
    for k, lv in enumerate(levels[1:]):
        assert lv.error <= target * 2 ** 4
    for lv, nxt in zip(levels, levels[1:]):
        assert nxt.triangles < lv.triangles


def test_switch_distances_follow_the_pixel_rule():
    levels = [Level(1.0, None, 0.0), Level(0.5, None, 0.1), Level(0.1, None, 0.4)]
    d = switch_distances(levels, diagonal=10.0)
    k = REFERENCE.image_height / (2 * math.tan(math.radians(REFERENCE.fov_degrees) / 2))
    assert d == pytest.approx([10.0 * k, 0.4 * k, 0.1 * k])
    assert all(a > b for a, b in zip(d, d[1:]))
    # the model's selection with one distance per level: nearest viewers get the last (finest) child
    assert anim.lod_child(d, 0.01 * k, 4) == 3 and anim.lod_child(d, 0.2 * k, 4) == 2
    assert anim.lod_child(d, 0.5 * k, 4) == 1 and anim.lod_child(d, 11 * k, 4) == 0


def test_dominated_levels_are_dropped():
    full, a, b, c = (Level(1.0, None, 0.0), Level(0.5, None, 0.3), Level(0.25, None, 0.2),
                     Level(0.1, None, 0.6))
    kept, dropped = drop_dominated([full, a, b, c])
    assert kept == [full, b, c] and dropped == [a]
    d = switch_distances(kept, 10.0)
    assert all(x > y for x, y in zip(d, d[1:]))


def _scene():
    p, t, n = sphere(radius=10.0, rings=24, segments=32)
    ball = make_geom(p, t, normals=n, name="ball", color=(0.5, 0.2, 0.1), material_index=0)
    shared = make_geom(p * 0.5, t, normals=n, name="pebble")
    proto = Prototype(name="pebble_proto", children=[shared])
    tiny = make_geom(p[:4], np.array([(0, 1, 2), (0, 2, 3)]), name="tiny")
    root = HRoot(name="r", children=[
        proto, Group(name="g", transform=GenOri(translation=(5.0, 0, 0)), children=[ball, tiny]),
        Instance(name="i1", prototype=proto), Instance(name="i2", prototype=proto,
                                                        transform=GenOri(translation=(30.0, 0, 0)))])
    return Scene([root]), ball, shared


def test_build_lods_rewrites_geoms_as_spec_7_13_wants():
    scene, ball, shared = _scene()
    stats = build_lods(scene, ConvertOptions(lod=(1.0, 0.5, 0.25)), Diagnostics(echo=False))
    group = scene.roots[0].children[1]
    lod_group = group.children[0]
    assert isinstance(lod_group, Group) and lod_group.name == "ball"
    op, *levels = lod_group.children
    assert isinstance(op, LOD)
    assert levels[-1] is ball                      # the full mesh, bit for bit, nearest
    counts = [len(decode_geom(g).triangles) for g in levels]
    assert counts == sorted(counts)                 # coarsest first
    d = op.distances
    assert len(d) == len(levels)
    assert all(a > b for a, b in zip(d, d[1:]))
    # the model's selection: far -> coarse, near -> the original, beyond d[0] -> nothing
    n = len(lod_group.children)
    assert anim.lod_child(d, d[0] * 2, n) == 0
    assert anim.lod_child(d, (d[0] + d[1]) / 2, n) == 1
    assert lod_group.children[anim.lod_child(d, 1e-6, n)] is ball
    # the operator sits at the mesh centre, in the group's units
    pos = decode_geom(ball).positions
    assert op.transform.translation == pytest.approx(tuple((pos.min(0) + pos.max(0)) / 2), abs=1e-9)
    # too small to simplify: left alone
    assert group.children[1].name == "tiny" and isinstance(group.children[1], Geom)
    # the prototype's mesh is simplified once for both instances
    proto = scene.roots[0].children[0]
    assert isinstance(proto.children[0].children[0], LOD)
    paths = [m["path"] for m in stats["meshes"]]
    assert len(paths) == 2 and sum("pebble" in p for p in paths) == 1
    for mesh in stats["meshes"]:
        levels = mesh["levels"]
        assert [lv["fraction"] for lv in levels] == [1.0, 0.5, 0.25]
        assert levels[0]["error"] == 0.0 and levels[-1]["error"] > 0
        assert levels[-1]["shown_beyond"] > levels[0]["shown_beyond"] == 0.0
    assert stats["reference"]["fov_degrees"] == 60.0 and stats["reference"]["image_height"] == 1080


def test_build_lods_levels_keep_appearance():
    scene, ball, _ = _scene()
    build_lods(scene, ConvertOptions(lod=(1.0, 0.3)), Diagnostics(echo=False))
    coarse = scene.roots[0].children[1].children[0].children[1]
    assert coarse.color == ball.color and coarse.material_index == ball.material_index
    assert decode_geom(coarse).normals is not None


@pytest.mark.parametrize("bits", [5, 14])
def test_coarser_levels_keep_the_texcoord_bits_of_level_0(bits):
    """Every coarser level's texture coordinates are level-0 values, on level 0's grid (not 12 bits)."""
    from hwtool.compress.decoder import decode
    from hwtool.optimize.streambits import stream_texcoord_bits

    p, t, n = sphere(radius=10.0, rings=24, segments=32)
    uv = np.c_[np.arctan2(p[:, 2], p[:, 0]) / math.pi, p[:, 1] / 10.0] * 0.999
    ball = make_geom(p, t, normals=n, texcoords=uv, name="ball", texture_index=1, texcoord_bits=bits)
    level0 = decode(ball.geometry).texcoords
    assert stream_texcoord_bits(level0) == bits
    scene = Scene([HRoot(name="r", children=[ball])])
    build_lods(scene, ConvertOptions(lod=(1.0, 0.5, 0.25)), Diagnostics(echo=False))
    op, *levels = scene.roots[0].children[0].children
    assert levels[-1] is ball and len(levels) == 3
    allowed = {tuple(row) for row in np.round(level0 * 32768).astype(np.int64)}
    for level in levels[:-1]:
        coarse = decode(level.geometry).texcoords
        assert stream_texcoord_bits(coarse) <= bits
        assert {tuple(row) for row in np.round(coarse * 32768).astype(np.int64)} <= allowed


@pytest.mark.parametrize("given, want", [((), (10, 4, 5)), (("position_bits",), (8, 4, 5)),
                                         (("position_bits", "color_bits"), (8, 4, 5))])
def test_coarser_levels_are_never_finer_than_level_0(given, want):
    """Levels are re-encoded at level 0's own bits (an 11-bit .hwb does not grow 16-bit levels),
    or at coarser ones the user stated; stating finer ones changes nothing."""
    from hwtool.compress.decoder import decode
    from hwtool.optimize.streambits import stream_bits

    p, t, n = sphere(radius=10.0, rings=24, segments=32)
    ball = make_geom(p, t, normals=n, colors=np.clip(0.5 + 0.5 * n, 0, 1), name="ball",
                     position_bits=10, normal_bits=4, color_bits=5)
    scene = Scene([HRoot(name="r", children=[ball])])
    build_lods(scene, ConvertOptions(lod=(1.0, 0.5), position_bits=8, color_bits=12,
                                     given_bits=frozenset(given)), Diagnostics(echo=False))
    op, coarse, full = scene.roots[0].children[0].children
    assert full is ball
    bits = stream_bits(decode(coarse.geometry))
    assert (bits["position_bits"], bits["normal_bits"], bits["color_bits"]) == want


def test_stream_texcoord_bits_of_trivial_coordinates():
    from hwtool.optimize.streambits import stream_texcoord_bits

    assert stream_texcoord_bits(np.zeros((3, 2))) == 1
    assert stream_texcoord_bits(np.array([[0.5, -0.25], [2.0 ** -15, 0.0]])) == 15


def test_cli_convert_with_lod_reports_levels(tmp_path, fixtures_dir):
    from hwtool.cli import main as cli_main

    src = fixtures_dir / "cg" / "sphere_p10n4.cg"
    out = tmp_path / "sphere.hwb"
    result = CliRunner().invoke(cli_main, ["convert", str(src), "-o", str(out), "--lod", "1,0.5,0.1", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    lod = report["stats"]["lod"]
    levels = lod["meshes"][0]["levels"]
    assert [lv["fraction"] for lv in levels] == [1.0, 0.5, 0.1]
    assert levels[1]["triangles"] < levels[0]["triangles"]
    assert out.exists()


def test_lod_chain_exports_as_msft_lod(tmp_path):
    from exporters.hw_gltf_eval import Gltf
    from hwtool.exporters import gltf

    scene, ball, _ = _scene()
    build_lods(scene, ConvertOptions(lod=(1.0, 0.5, 0.2)), Diagnostics(echo=False))
    path = tmp_path / "lod.glb"
    gltf.write(scene, path, None, Diagnostics(echo=False))
    doc = Gltf(path).json
    node = next(n for n in doc["nodes"] if n.get("name") == "ball")
    ids = node["extensions"]["MSFT_lod"]["ids"]
    assert [doc["nodes"][i]["name"] for i in ids] == ["ball.lod1", "ball.lod2"]
    coverage = node["extras"]["MSFT_screencoverage"]
    assert len(coverage) == 3 and coverage[0] > coverage[1] > coverage[2] > 0
    tri = [doc["accessors"][doc["meshes"][doc["nodes"][i]["mesh"]]["primitives"][0]["indices"]]["count"] // 3
           for i in [doc["nodes"].index(node)] + ids]
    assert tri == sorted(tri, reverse=True)


def _segment_distance_by_sampling(p, a, b, n=20001):
    s = np.linspace(0.0, 1.0, n)[:, None]
    return float(np.linalg.norm(a + s * (b - a) - p, axis=1).min())


@pytest.mark.parametrize("corners", [
    [(0, 0, 0), (0, 0, 0), (1, 0, 0)],      # two corners coincide (was ZeroDivisionError)
    [(0, 0, 0), (1, 0, 0), (0, 0, 0)],
    [(1, 0, 0), (0, 0, 0), (0, 0, 0)],
    [(0, 0, 0), (2, 0, 0), (1, 0, 0)],      # collinear, distinct
    [(0.3, 0.2, 0.1)] * 3,                  # a point
])
def test_zero_area_triangles_are_measured_as_their_edges(corners):
    a, b, c = (np.array(v, float) for v in corners)
    rng = np.random.default_rng(3)
    points = rng.uniform(-1.5, 2.5, (40, 3))
    got = point_triangle_distance(points, np.tile(a, (40, 1)), np.tile(b, (40, 1)), np.tile(c, (40, 1)))
    for p, d in zip(points, got):
        expected = min(_segment_distance_by_sampling(p, u, v) for u, v in ((a, b), (b, c), (c, a)))
        assert d == pytest.approx(expected, abs=1e-3)
        assert d <= expected + 1e-12


def test_hausdorff_of_a_mesh_with_zero_area_triangles():
    p, t = grid(8)
    p = np.vstack([p, p[:1]])                       # a duplicate of vertex 0 ...
    t = np.vstack([t, [(0, len(p) - 1, 1)]])        # ... in a zero-area triangle
    assert hausdorff(p, t, p, t[:-1]) == pytest.approx(0.0, abs=1e-9)


def test_simplification_does_not_depend_on_the_units():
    """The same mesh in metres or in centimetres keeps the same triangles at the same relative
    error (fast-simplification's own thresholds are absolute: before the mesh was scaled for
    it, the bunny at 25 % kept 0.31 % of its diagonal as error in metres, 0.09 % in cm)."""
    p, t = grid(40)
    p = p + np.c_[np.zeros((len(p), 2)), 0.03 * np.sin(9 * p[:, 0]) * np.cos(7 * p[:, 1])]
    small, large = simplify(p * 0.01, t, 0.25), simplify(p * 100.0, t, 0.25)
    np.testing.assert_array_equal(small.triangles, large.triangles)
    np.testing.assert_allclose(small.positions * 1e4, large.positions, rtol=1e-9, atol=1e-9)
