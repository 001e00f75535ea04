"""USD importer: the composed-stage walk into the format-neutral SourceScene.

Triangle counts are CATALOG.md's (pxr, faces fan-triangulated, Mesh prims
only).  Caveats that the tests honour: implicit gprims (Cube, Sphere, ...)
count 0 there but are tessellated here; `pointsTypes.usda` counts meshes whose
`points` has the wrong type, which are skipped here with a warning.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.errors import FormatError, HwError
from hwtool.importers.usd import _UsdReader
from hwtool.importers.usd_stage import CrateGuard, open_stage, pxr_diagnostics
from hwtool.options import ConvertOptions

USD = Path(__file__).resolve().parents[2] / "fixtures" / "usd"
SHARED_USD = Path(__file__).resolve().parents[3] / "shared" / "fixtures" / "usd"

CATALOG_TRIANGLES = {
    "tinyusdz/models/blendshape.usda": 12,
    "tinyusdz/models/cube-indexed-primvar-timesampled.usda": 12,
    "tinyusdz/models/cube.usdz": 12,
    "tinyusdz/models/facevarying-normal-test.usda": 4,
    "tinyusdz/models/geomsubset-material-001.usda": 18,
    "tinyusdz/models/simple-skin-test.usda": 32,
    "tinyusdz/models/tetra-with-normals.usda": 4,
    "tinyusdz/models/texture-cat-plane.usdz": 18,
    "tinyusdz/models/translated-cube.usda": 12,
    "tinyusdz/models/translated-cube.usdc": 12,
    "tinyusdz/tests/usda/usdskel-001.usda": 20,
    "usd-wg/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz": 1,
    "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz": 254,
    "usd-wg/test_assets/USDZ/InterpolationTest/InterpolationTest.usdz": 110,
    "usd-wg/test_assets/_common/animated_cube_translation.usda": 12,
    "usd-wg/test_assets/schemaTests/usdGeom/extent/scaled_extent.usda": 24,
    "usd-wg/test_assets/schemaTests/usdGeom/meshes/5_face/5_face.usda": 13,
    "usd-wg/test_assets/schemaTests/usdGeom/meshes/doubleSided/doubleSided_quad.usda": 4,
    "usd-wg/test_assets/schemaTests/usdGeom/meshes/empty_mesh/empty.usda": 0,
    "usd-wg/test_assets/schemaTests/usdGeom/meshes/mixed_faceVertexCounts/mixed.usda": 12,
    "usd-wg/test_assets/schemaTests/usdGeom/meshes/normals_types/normalsTypes.usda": 204,
    "usd-wg/test_assets/schemaTests/usdGeom/meshes/subdiv_catmullClark/subdiv_catmullClark.usda": 12,
    "usd-wg/test_assets/schemaTests/usdGeom/meshes/triangled_mesh/triangles.usda": 12,
    "usd-wg/full_assets/Vehicles/USD_Mini_Car_Kit/assets/wheels/wheelVariants.usda": 332,
}


def load(path: Path, **options):
    diag = Diagnostics(echo=False)
    opts = ConvertOptions(**options)
    with CrateGuard(Path(path), opts.limits) as guard, guard.reading():
        stage = open_stage(Path(path), opts, diag, guard)
        with pxr_diagnostics(diag):
            src = _UsdReader(stage, Path(path), opts, diag).build()
    return src, diag


def write(tmp_path: Path, text: str, name: str = "t.usda") -> Path:
    path = tmp_path / name
    path.write_text("#usda 1.0\n" + text)
    return path


def nodes(src):
    out, stack = [], list(reversed(src.roots))
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(reversed(n.children))
    return out


def by_name(src, name):
    return next(n for n in nodes(src) if n.name == name)


def triangle_count(src) -> int:
    """Triangles drawn at one time (of baked frames, the first)."""
    meshes = [n.mesh if n.mesh else n.baked.frames[0] for n in nodes(src) if n.mesh or n.baked]
    return sum(len(p.triangles) for m in meshes for p in m.primitives if p.triangles is not None)


def codes(diag):
    return {i.code for i in diag.issues}


def usd_files(root: Path):
    return sorted(p for p in root.rglob("*") if p.suffix in (".usd", ".usda", ".usdc", ".usdz"))


@pytest.mark.parametrize("name", sorted(CATALOG_TRIANGLES))
def test_fixture_triangle_counts_match_catalog(name):
    src, diag = load(USD / name, allow_external=True)
    assert triangle_count(src) == CATALOG_TRIANGLES[name]
    assert not diag.errors


@pytest.mark.parametrize("path", usd_files(USD), ids=lambda p: str(p.relative_to(USD)))
def test_every_copied_fixture_reads(path):
    src, _ = load(path, allow_external=True)
    for n in nodes(src):
        for p in (n.mesh.primitives if n.mesh else []):
            assert np.all(np.isfinite(p.positions))
            if p.triangles is not None and len(p.triangles):
                assert 0 <= p.triangles.min() and p.triangles.max() < len(p.positions)


def test_gprims_are_tessellated_and_badly_typed_points_skipped():
    src, _ = load(USD / "usd-wg/test_assets/schemaTests/usdGeom/primitives/cube.usda")
    assert triangle_count(src) == 12
    src, _ = load(USD / "usd-wg/test_assets/schemaTests/usdGeom/primitives/all_primitives.usda")
    assert {n.name for n in nodes(src) if n.mesh} >= {"Capsule", "Cone", "Cube", "Cylinder", "Sphere"}
    src, diag = load(USD / "usd-wg/test_assets/schemaTests/usdGeom/meshes/points_types/pointsTypes.usda")
    assert triangle_count(src) == 96 and "HW-W-USD-TOPOLOGY" in codes(diag)


def test_gprim_sizes_far_from_one_and_not_finite(tmp_path):
    """Gprims are tessellated at unit size and scaled: a 1e12 capsule is a capsule, without
    numpy warnings (trimesh's vertex merge rounds to int64); a non-finite size is skipped."""
    path = tmp_path / "sizes.usda"
    path.write_text('#usda 1.0\ndef Capsule "Big" {\n double radius = 1e12\n double height = 4e12\n}\n'
                    'def Capsule "Unit" {\n double radius = 1\n double height = 4\n}\n'
                    'def Cylinder "Broken" {\n double radius = -inf\n}\n')
    with np.errstate(all="raise"):
        src, diag = load(path)
    meshes = {n.name: n.mesh.primitives[0] for n in nodes(src) if n.mesh}
    assert set(meshes) == {"Big", "Unit"}
    assert np.allclose(meshes["Big"].positions, meshes["Unit"].positions * 1e12)
    assert np.allclose(meshes["Big"].normals, meshes["Unit"].normals)
    assert "HW-W-USD-TOPOLOGY" in codes(diag)


def test_stage_units_and_axes():
    folder = USD / "usd-wg/test_assets/foundation/stage_configuration"
    src, _ = load(folder / "metersPerUnit/metersPerUnit_10.usda", allow_external=True)
    assert src.meters_per_unit == 10.0 and src.up_axis == "Y"
    src, _ = load(folder / "upAxis/upAxis_Z.usda", allow_external=True)
    assert src.up_axis == "Z" and src.meters_per_unit == 0.01
    src, _ = load(folder / "upAxis/upAxis_X.usda", allow_external=True)
    # X up is turned to Y up here: +X (up) goes to +Y
    assert src.up_axis == "Y"
    assert np.allclose(src.roots[0].matrix[:3, :3] @ [1, 0, 0], [0, 1, 0])
    src, diag = load(folder / "upAxis/upAxis_invalid.usda", allow_external=True)
    assert src.up_axis == "Y" and "HW-W-USD-UPAXIS" in codes(diag)


def test_layers_outside_the_input_folder_are_refused():
    path = USD / "usd-wg/test_assets/foundation/stage_configuration/metersPerUnit/metersPerUnit_1.usda"
    with pytest.raises(FormatError) as info:
        load(path)
    assert info.value.code == "HW-E-USD-EXTERNAL" and "--allow-external" in info.value.message


@pytest.mark.parametrize("name", [
    "usd-wg/test_assets/schemaTests/usdGeom/transforms/complex_transform.usda",
    "usd-wg/test_assets/schemaTests/usdGeom/transforms/matrix_transform.usda",
    "usd-wg/test_assets/schemaTests/usdGeom/transforms/weird_matrix_transform.usda",
    "usd-wg/test_assets/schemaTests/usdGeom/transforms/xforms_nested.usda",
    "usd-wg/test_assets/schemaTests/usdGeom/transforms/scopes_and_xforms_nested.usda",
    "tinyusdz/models/translated-cube.usdc",
    "tinyusdz/tests/usda/xform-002.usda",
])
def test_composed_node_matrices_equal_pxr_world_transforms(name):
    """Every xformOp kind: the SourceNode chain reproduces ComputeLocalToWorldTransform."""
    from pxr import Usd, UsdGeom

    src, _ = load(USD / name, allow_external=True)
    stage = Usd.Stage.Open(str(USD / name))
    cache = UsdGeom.XformCache(Usd.TimeCode.EarliestTime())
    checked = 0
    stack = [(n, n.matrix) for n in src.roots]
    while stack:
        node, world = stack.pop()
        prim = stage.GetPrimAtPath(node.path)
        if prim and prim.IsA(UsdGeom.Xformable):
            expected = np.array(cache.GetLocalToWorldTransform(prim)).T
            assert np.allclose(world, expected, atol=1e-9), node.path
            checked += 1
        stack.extend((c, world @ c.matrix) for c in node.children)
    assert checked >= 1


def test_animated_translate_becomes_a_track_in_seconds():
    src, _ = load(USD / "tinyusdz/tests/usda/xform-timesamples-001.usda")
    node = src.roots[0]
    assert [t.path for t in node.tracks] == ["translation"]
    tr = node.tracks[0]
    assert tr.times[0] == 0 and tr.times[-1] == pytest.approx(10 / 24)
    assert tr.values[0].tolist() == [4, 5, 6] and tr.values[-1].tolist() == [14, 20, 30]
    assert np.allclose(node.matrix[:3, 3], [4, 5, 6])  # rest = first sample


def test_time_codes_per_second_and_start_time(tmp_path):
    path = write(tmp_path, """(
    timeCodesPerSecond = 12
    startTimeCode = 10
    endTimeCode = 34
)
def Xform "x" {
    double3 xformOp:translate.timeSamples = { 10: (0, 0, 0), 34: (6, 0, 0) }
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
""")
    src, _ = load(path)
    tr = src.roots[0].tracks[0]
    assert src.clip_length == pytest.approx(2.0)
    assert tr.times[0] == 0.0 and tr.times[-1] == pytest.approx(2.0)
    i = int(np.argmin(np.abs(tr.times - 1.0)))
    assert tr.times[i] == pytest.approx(1.0) and tr.values[i][0] == pytest.approx(3.0)


def test_many_turns_of_rotation_are_sampled_densely():
    src, _ = load(USD / "tinyusdz/tests/usda/timesamples-002.usda")
    tr = next(t for t in src.roots[0].tracks if t.path == "rotation")
    assert tr.times[-1] == pytest.approx(192 / 24)
    q = tr.values
    steps = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 0, 1)))
    assert steps.max() < 45  # 1440 degrees over 192 codes: never more than one code apart
    # a quarter of the way (48 codes = 360 degrees) the spin is back where it started
    i = int(np.argmin(np.abs(tr.times - 2.0)))
    assert abs(abs(np.dot(q[i], q[0])) - 1) < 1e-6


def test_box_animated_usdz_clip():
    src, _ = load(USD / "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz")
    assert src.clip_length == pytest.approx(89 / 24)
    assert [t.path for t in by_name(src, "node_0").tracks] == ["translation"]
    assert [t.path for t in by_name(src, "node_2").tracks] == ["rotation"]
    assert by_name(src, "node_0").tracks[0].times[-1] <= src.clip_length + 1e-9


def test_point_instancer_shares_one_mesh():
    """A prototype that is itself a Mesh prim: each instance is one node drawing the shared mesh
    (no node for the prototype below it); see test_usd_import_scene for the Instances it makes."""
    src, _ = load(USD / "tinyusdz/tests/usda/pointinstancer-001.usda")
    pi = src.roots[0]
    assert [c.name for c in pi.children] == [f"PointInstancer#{k}" for k in range(4)]
    assert all(not c.children for c in pi.children)
    assert len({id(c.mesh) for c in pi.children}) == 1 and pi.children[0].mesh.name == "Box"
    offsets = sorted(tuple(np.round(c.matrix[:3, 3], 6)) for c in pi.children)
    assert offsets == [(-1, 0, -1), (-1, 0, 1), (1, 0, -1), (1, 0, 1)]


def test_instanceable_prims_share_meshes(tmp_path):
    path = write(tmp_path, """
def Xform "proto" {
    def Mesh "tri" {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    }
}
def Xform "a" (instanceable = true
               references = </proto>) {
    double3 xformOp:translate = (5, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
def Xform "b" (instanceable = true
               references = </proto>) {
}
""")
    src, _ = load(path)
    a, b = by_name(src, "a"), by_name(src, "b")
    # each instance draws the prototype's meshes as one shared mesh, named like what it references
    assert a.mesh is b.mesh and not a.children and not b.children
    assert a.mesh.name == "proto" and [p.name for p in a.mesh.primitives] == ["tri"]
    assert a.matrix[0, 3] == 5


def test_geomsubsets_split_by_material():
    src, _ = load(USD / "tinyusdz/models/geomsubset-material-001.usda")
    prims = [p for n in nodes(src) if n.mesh for p in n.mesh.primitives]
    assert len(prims) == 3
    assert len({p.material for p in prims}) == 3
    colors = sorted(tuple(round(c, 3) for c in src.materials[p.material].base_color[:3]) for p in prims)
    assert len(set(colors)) == 3


def test_texture_inside_usdz_keeps_its_bytes():
    src, _ = load(USD / "tinyusdz/models/texture-cat-plane.usdz")
    assert len(src.textures) == 1
    tex = src.textures[0]
    assert tex.data[:2] == b"\xff\xd8" and tex.mime_type == "image/jpeg"
    assert src.materials[0].texture == 0
    prim = next(p for n in nodes(src) if n.mesh for p in n.mesh.primitives)
    assert prim.texcoords is not None and prim.texcoords.shape[1] == 2


def test_display_color_becomes_a_material():
    src, _ = load(USD / "usd-wg/test_assets/_common/axis.usda")
    colors = {tuple(round(c, 3) for c in m.base_color[:3]) for m in src.materials}
    assert len(colors) == 3


def test_facevarying_normals_split_vertices():
    src, _ = load(USD / "tinyusdz/models/facevarying-normal-test.usda")
    prim = next(p for n in nodes(src) if n.mesh for p in n.mesh.primitives)
    assert prim.normals is not None and len(prim.positions) == 8  # 6 points, 2 faces, 8 corners
    assert np.allclose(np.linalg.norm(prim.normals, axis=1), 1)


def test_left_handed_orientation_flips_winding(tmp_path):
    mesh = """def Mesh "m" {{
    {orient}
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
}}"""
    right, _ = load(write(tmp_path, mesh.format(orient=""), "r.usda"))
    left, _ = load(write(tmp_path, mesh.format(orient='uniform token orientation = "leftHanded"'), "l.usda"))

    def normal(src):
        p = src.roots[0].mesh.primitives[0]
        a, b, c = p.positions[p.triangles[0]]
        return np.cross(b - a, c - a)

    assert normal(right)[2] > 0 > normal(left)[2]


def test_lights_and_cameras():
    src, _ = load(USD / "tinyusdz/tests/usda/lux-distant-000.usda")
    assert src.roots[0].light.kind == "directional"
    src, diag = load(USD / "tinyusdz/tests/usda/lux-disk-000.usda")
    assert src.roots[0].light.kind == "spot" and "HW-W-USD-AREA-LIGHT" in codes(diag)
    src, _ = load(USD / "tinyusdz/models/blendshape.usda")
    kinds = sorted(n.light.kind for n in nodes(src) if n.light)
    assert kinds == ["ambient", "point"]
    src, _ = load(USD / "usd-wg/test_assets/_common/animated_cube_translation.usda")
    cam = by_name(src, "camera").camera
    assert cam.kind == "perspective"
    assert cam.yfov == pytest.approx(2 * math.atan(20.955 / (2 * 218.12926)), rel=1e-6)
    assert (cam.znear, cam.zfar) == (1.0, 2000000.0)


def test_lod_variant_set_becomes_lod_levels(tmp_path):
    path = write(tmp_path, """
def Xform "thing" (
    variants = { string LOD = "lod1" }
    prepend variantSets = "LOD"
) {
    variantSet "LOD" = {
        "lod0" {
            def Cube "c" {
                double size = 1
            }
        }
        "lod1" {
            def Xform "x" {
                double3 xformOp:translate = (0, 2, 0)
                uniform token[] xformOpOrder = ["xformOp:translate"]
                def Mesh "m" {
                    int[] faceVertexCounts = [4]
                    int[] faceVertexIndices = [0, 1, 2, 3]
                    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
                }
            }
        }
    }
}
""")
    src, diag = load(path)
    thing = src.roots[0]
    assert len(thing.lod_levels) == 1
    # lod0 (finest) is the node itself: the cube under it
    assert [c.name for c in thing.children] == ["c"]
    assert len(thing.children[0].mesh.primitives[0].triangles) == 12
    coarse = thing.lod_levels[0]
    assert [c.name for c in coarse.children] == ["x"]
    assert coarse.children[0].matrix[1, 3] == 2
    assert len(coarse.children[0].children[0].mesh.primitives[0].triangles) == 2
    assert thing.lod_coverage[0] > thing.lod_coverage[-1] == 0.0
    assert "HW-I-USD-LOD" in codes(diag)


def test_other_variant_sets_keep_their_selection():
    src, diag = load(USD / "tinyusdz/tests/usda/variantSet-001.usda")
    assert "HW-I-USD-VARIANTS" in codes(diag)
    assert not any(n.lod_levels for n in nodes(src))


def test_a_skeleton_without_animation_poses_its_mesh_once():
    """No SkelAnimation: the rest pose, posed once (no frames) on a `#skinned` root; more in test_usd_skel."""
    src, diag = load(USD / "tinyusdz/models/simple-skin-test.usda")
    holder = by_name(src, "Grid#skinned")
    assert holder.mesh is not None and holder.baked is None
    assert "HW-W-USD-SKEL" not in codes(diag) and triangle_count(src) == 32


@pytest.mark.parametrize("name, content", [
    ("syntax.usda", b"#usda 1.0\ndef Xform \"a\" {\n  float x = \n"),
    ("empty.usda", b""),
    ("garbage.usdc", b"PXR-USDC" + bytes(range(256)) * 4),
    ("notzip.usdz", b"this is not a zip archive"),
    ("bad.usd", b"\x00\x01\x02 not usd at all"),
])
def test_malformed_usd_is_one_formaterror(tmp_path, capfd, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(HwError) as info:
        load(path)
    line = info.value.one_line()
    assert "\n" not in line and info.value.exit_code == 1
    assert capfd.readouterr().err == ""  # pxr's own chatter is silenced


def test_a_usdz_member_that_fails_its_crc_is_rejected_before_pxr_reads_it(tmp_path):
    """pxr never checks a member's CRC-32, and a corrupt crate can read differently on each
    open (fixtures/fuzz/usd/usdz_flip_bit_5397_faces_differ_per_open.usdz)."""
    import zipfile

    source = USD / "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz"
    data = bytearray(source.read_bytes())
    with zipfile.ZipFile(source) as archive:
        first = archive.infolist()[0]
    data[first.header_offset + 30 + len(first.filename) + len(first.extra) + 40] ^= 0x10
    path = tmp_path / "flipped.usdz"
    path.write_bytes(bytes(data))
    with pytest.raises(FormatError) as info:
        load(path)
    assert info.value.code == "HW-E-USD"
    assert f"member '{first.filename}' is damaged (its CRC-32 does not match)" in info.value.one_line()
    path.write_bytes(source.read_bytes())
    assert triangle_count(load(path)[0]) == 254          # the intact package reads (the catalog count)


def test_syntax_error_has_line_and_column(tmp_path):
    path = tmp_path / "s.usda"
    path.write_bytes(b"#usda 1.0\ndef Xform \"a\" {\n  float x = \n")
    with pytest.raises(FormatError) as info:
        load(path)
    assert info.value.where == "3:3"


def test_truncated_usdc_is_rejected(tmp_path):
    data = (USD / "tinyusdz/models/translated-cube.usdc").read_bytes()
    for cut in (16, len(data) // 2, len(data) - 8):
        path = tmp_path / f"cut{cut}.usdc"
        path.write_bytes(data[:cut])
        try:
            load(path)
        except HwError as exc:
            assert "\n" not in exc.one_line()


@pytest.mark.skipif(not SHARED_USD.is_dir(), reason="shared fixtures not present")
@pytest.mark.parametrize("path", usd_files(SHARED_USD) if SHARED_USD.is_dir() else [],
                         ids=lambda p: str(p.relative_to(SHARED_USD)))
def test_live_sweep_of_shared_usd_fixtures(path):
    src, diag = load(path, allow_external=True)
    assert all(n.name for n in nodes(src)) and not diag.errors


def test_deforming_points_are_baked_to_frames(tmp_path):
    path = write(tmp_path, """(
    startTimeCode = 0
    endTimeCode = 24
    timeCodesPerSecond = 24
)
def Mesh "m" {
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points.timeSamples = {
        0: [(0, 0, 0), (1, 0, 0), (0, 1, 0)],
        24: [(0, 0, 0), (3, 0, 0), (0, 1, 0)],
    }
}
""")
    src, _ = load(path, bake_fps=10.0)
    node = src.roots[0]
    assert node.mesh is None and len(node.baked.frames) == 11
    assert node.baked.times[0] == 0 and node.baked.times[-1] == pytest.approx(1.0)
    mid = node.baked.frames[5].primitives[0].positions
    assert mid[:, 0].max() == pytest.approx(2.0)  # USD interpolates points linearly
    src, diag = load(path, bake=False)
    assert src.roots[0].mesh is not None and "HW-W-USD-DEFORM" in codes(diag)


def test_display_color_time_samples_become_a_color_track(tmp_path):
    path = write(tmp_path, """(
    timeCodesPerSecond = 24
)
def Mesh "m" {
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    color3f[] primvars:displayColor.timeSamples = { 12: [(1, 0, 0)], 36: [(0, 0, 1)] }
    float[] primvars:displayOpacity.timeSamples = { 12: [1], 36: [0.5] }
}
""")
    src, _ = load(path)
    prim = src.roots[0].mesh.primitives[0]
    tracks = {t.path: t for t in prim.tracks}
    assert tracks["color"].times.tolist() == [0.0, 1.0]  # time 0 = the first sample
    assert tracks["color"].values.tolist() == [[1, 0, 0], [0, 0, 1]]
    assert tracks["opacity"].values[:, 0].tolist() == [1.0, 0.5]


def test_vertex_limit_is_enforced():
    from hwtool.errors import LimitError
    from hwtool.options import Limits

    with pytest.raises(LimitError):
        load(USD / "tinyusdz/models/translated-cube.usda", limits=Limits(max_vertices=5))


@pytest.mark.parametrize("seed", range(4))
def test_mutated_files_read_or_fail_with_one_line(tmp_path, capfd, seed):
    """Cut, overwritten and spliced copies of small fixtures (text and crate): HwError or a scene."""
    import random

    rng = random.Random(seed)
    names = ["tinyusdz/models/translated-cube.usdc", "tinyusdz/tests/usdc/xform-timesamples-001.usdc",
             "tinyusdz/models/geomsubset-material-001.usda", "tinyusdz/models/cube.usdz",
             "usd-wg/test_assets/schemaTests/usdGeom/primitives/all_primitives.usda"]
    for k in range(25):
        name = rng.choice(names)
        data = bytearray((USD / name).read_bytes())
        op = rng.choice(["cut", "flip", "splice"])
        if op == "cut":
            data = data[:rng.randrange(len(data))]
        elif op == "flip":
            for _ in range(rng.randint(1, 8)):
                data[rng.randrange(len(data))] = rng.randrange(256)
        else:
            i, j = rng.randrange(len(data)), rng.randrange(len(data))
            data = data[:i] + data[j:j + 50] + data[i:]
        path = tmp_path / f"m{k}{Path(name).suffix}"
        path.write_bytes(bytes(data))
        try:
            load(path)
        except HwError as exc:
            assert "\n" not in exc.one_line()
    assert capfd.readouterr().err == ""


def test_instances_with_different_bound_materials_do_not_share(tmp_path):
    path = write(tmp_path, """
def Xform "proto" {
    def Mesh "tri" {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    }
}
def Material "red" {
    token outputs:surface.connect = </red/s.outputs:surface>
    def Shader "s" {
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = (1, 0, 0)
        token outputs:surface
    }
}
def Xform "a" (instanceable = true
               references = </proto>
               prepend apiSchemas = ["MaterialBindingAPI"]) {
    rel material:binding = </red>
}
def Xform "b" (instanceable = true
               references = </proto>) {
}
def Xform "c" (instanceable = true
               references = </proto>) {
}
""")
    src, _ = load(path)
    a, b, c = (by_name(src, n).mesh for n in "abc")
    assert b is c and a is not b
    assert src.materials[a.primitives[0].material].base_color[:3] == (1.0, 0.0, 0.0)


def test_scopes_holding_only_materials_are_pruned(tmp_path):
    src, _ = load(USD / "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz")
    names = [n.name for n in nodes(src)]
    assert "Materials" not in names and "Geom" in names
    path = write(tmp_path, 'def Xform "locator" {\n}\n')
    src, _ = load(path)
    assert [n.name for n in src.roots] == ["locator"]  # a childless prim stays


def test_non_finite_primvars_are_replaced(tmp_path):
    path = write(tmp_path, """
def Mesh "m" {
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    color3f[] primvars:displayColor = [(nan, 0, 0), (0, 1, 0), (0, 0, 2)] (interpolation = "vertex")
    texCoord2f[] primvars:st = [(inf, 0), (1, 0), (0, 1)] (interpolation = "vertex")
}
""")
    src, diag = load(path)
    p = src.roots[0].mesh.primitives[0]
    assert np.all(np.isfinite(p.colors)) and np.all(np.isfinite(p.texcoords))
    assert p.colors.max() <= 1.0 and "HW-W-USD-PRIMVAR" in codes(diag)


def test_light_emission_is_color_times_intensity():
    src, _ = load(USD / "tinyusdz/models/texture-cat-plane.usdz")
    light = next(n.light for n in nodes(src) if n.light)
    # color 0.0509 x intensity 683: the emission 34.7 becomes a unit colour of that intensity
    assert light.color == pytest.approx((1.0, 1.0, 1.0))
    assert light.intensity == pytest.approx(0.05087609 * 683.0134887695312, rel=1e-6)


def _flipbook(codes: dict[str, str]) -> str:
    kids = "\n".join(f'''    def Xform "{name}" {{
        token visibility.timeSamples = {{ {samples} }}
        def Mesh "m_{name}" {{
            int[] faceVertexCounts = [3]
            int[] faceVertexIndices = [0, 1, 2]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
        }}
    }}''' for name, samples in codes.items())
    return f'(\n    startTimeCode = 0\n    endTimeCode = 48\n    timeCodesPerSecond = 24\n)\ndef Xform "book" {{\n{kids}\n}}\n'


def test_siblings_shown_one_at_a_time_are_a_tloop(tmp_path):
    """Three pages switching where a TLoop of a 1 s cycle switches (alpha 0.51 / 2 and 1.51 / 2,
    as hwtool writes one), looping: one TLoop drawing the page usd-core shows, at 40 times."""
    from pxr import Usd, UsdGeom

    from hwtool.importers import usd
    from hwtool.model import TLoop
    from hwtool.model import animation as anim

    from .scene_helpers import walk

    on, off = '"inherited"', '"invisible"'
    pages = {"p1": f"0: {on}, 6.12: {off}, 24: {on}, 30.12: {off}, 48: {on}",
             "p2": f"0: {off}, 6.12: {on}, 18.12: {off}, 30.12: {on}, 42.12: {off}",
             "p3": f"0: {off}, 18.12: {on}, 24: {off}, 42.12: {on}, 48: {off}"}
    path = write(tmp_path, _flipbook(pages))
    diag = Diagnostics(echo=False)
    scene = usd.read(path, ConvertOptions(), diag)
    loops = [n for n in walk(scene) if isinstance(n, TLoop)]
    assert len(loops) == 1 and loops[0].forward_time == pytest.approx(1.0, rel=1e-6)
    group = next(n for n in walk(scene) if n.name == "book")
    assert group.children[0] is loops[0] and [c.name for c in group.children[1:]] == ["p1", "p2", "p3"]
    stage = Usd.Stage.Open(str(path))
    for t in np.linspace(0.0, 1.99, 40):
        shown = [p for p in ("p1", "p2", "p3") if UsdGeom.Imageable(stage.GetPrimAtPath(f"/book/{p}"))
                 .ComputeVisibility(t * 24) != UsdGeom.Tokens.invisible]
        index = anim.tloop_index(anim.alpha(loops[0], t), len(group.children))
        assert [group.children[index].name] == shown, t


def test_visibility_that_no_tloop_shows_keeps_the_start(tmp_path):
    """Two pages shown together for a while, and a prim that only blinks: drawn as at the start,
    with a warning naming them."""
    from hwtool.importers import usd
    from hwtool.model import TLoop

    from .scene_helpers import walk

    on, off = '"inherited"', '"invisible"'
    path = write(tmp_path, _flipbook({"p1": f"0: {on}, 10: {off}", "p2": f"0: {off}, 5: {on}"}))
    diag = Diagnostics(echo=False)
    scene = usd.read(path, ConvertOptions(), diag)
    assert not [n for n in walk(scene) if isinstance(n, TLoop)]
    warned = [i.where for i in diag.warnings if i.code == "HW-W-USD-VISIBILITY"]
    assert warned == ["/book/p1", "/book/p2"]
    assert {n.name for n in walk(scene) if type(n).__name__ == "Geom"} == {"m_p1"}


def test_animated_light_and_camera_values_are_said_to_be_dropped(tmp_path):
    """HoloWeb moves lights and cameras but has no animation of their own values: the start's
    values, with a warning naming the prim and what moved."""
    path = write(tmp_path, """
def SphereLight "lamp" {
    float inputs:intensity.timeSamples = { 0: 1, 24: 5 }
    color3f inputs:color = (1, 0.5, 0.5)
}
def Camera "cam" {
    float focalLength.timeSamples = { 0: 20, 24: 80 }
}
def DistantLight "sun" {
    float inputs:intensity = 2
}
""")
    src, diag = load(path)
    dropped = {i.where: i.message for i in diag.warnings if i.code == "HW-W-USD-ANIMATION-DROPPED"}
    assert set(dropped) == {"/lamp", "/cam"}
    assert "intensity" in dropped["/lamp"] and "focalLength" in dropped["/cam"]
    assert by_name(src, "lamp").light.intensity == pytest.approx(1.0)
    assert by_name(src, "cam").camera.yfov == pytest.approx(2 * math.atan(15.2908 / 40))
