"""scenebuild: transform splitting, baking, track resampling and the SourceScene -> Scene mapping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hwtool.binary.structure import preorder
from hwtool.diagnostics import Diagnostics, Severity
from hwtool.importers.scenebuild import (bake_linear, build_scene, conversion_matrix, span_length,
                                         split_linear_parts, split_matrix, trs_matrices)
from hwtool.importers.scenebuild_source import (SourceCamera, SourceLight, SourceMaterial, SourceMesh,
                                                SourceNode, SourcePrimitive, SourceScene)
from hwtool.importers.scenebuild_tracks import Track, dense_times, evaluate, linearize, slerp
from hwtool.model import Flags, children_of
from hwtool.model import animation as anim
from hwtool.model.validate import validate
from hwtool.model.walk import iter_nodes

from .gltf_helpers import world_transforms

finite = st.floats(-10, 10, allow_nan=False)


def _quat(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.array([*(axis * np.sin(angle / 2)), np.cos(angle / 2)])


def _cube() -> SourcePrimitive:
    p = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    tris = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                     [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return SourcePrimitive(positions=p, triangles=tris)


# --- split_matrix -----------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(st.tuples(finite, finite, finite),
       st.tuples(finite, finite, finite).filter(lambda a: np.linalg.norm(a) > 0.1),
       st.floats(-3, 3), st.tuples(st.floats(0.2, 5), st.floats(0.2, 5), st.floats(0.2, 5)),
       st.booleans())
def test_split_reconstructs_the_matrix(t, axis, angle, scale, mirror):
    s = np.array(scale) * (np.array([-1, 1, 1]) if mirror else 1)
    m = trs_matrices(np.array([t]), _quat(axis, angle)[None], s[None])[0]
    split = split_matrix(m)
    rebuilt = np.eye(4)
    rebuilt[:3, :3] = split.rotation @ (split.scale * split.residual)
    rebuilt[:3, 3] = split.translation
    assert np.allclose(rebuilt, m, atol=1e-9)
    assert np.isclose(np.linalg.det(split.rotation), 1.0)
    assert np.isclose(abs(np.linalg.det(split.residual)), 1.0)
    assert (np.linalg.det(split.residual) < 0) == mirror


def test_similarity_has_no_residual_and_nonuniform_is_named():
    m = trs_matrices(np.array([[1.0, 2, 3]]), _quat([0, 1, 0], 0.7)[None], np.array([[2.0, 2, 2]]))[0]
    assert not split_matrix(m).has_residual
    assert split_matrix(m).scale == pytest.approx(2.0)
    nonuniform = trs_matrices(np.zeros((1, 3)), _quat([0, 0, 1], 0.3)[None], np.array([[1.0, 2, 1]]))[0]
    assert split_matrix(nonuniform).residual_kinds() == ["nonuniform"]
    mirror = np.diag([-1.0, 1, 1, 1])
    assert split_matrix(mirror).residual_kinds() == ["negative"]
    shear = np.eye(4)
    shear[0, 1] = 0.5
    assert "shear" in split_matrix(shear).residual_kinds()


@pytest.mark.parametrize("odd", [None, [1.0, 2.0, 0.5], [-1.0, 2.0, 0.5]])
def test_stacked_split_matches_one_matrix_at_a_time(odd):
    """`split_linear_parts` of a stack (read off directly when every part is a similarity, by
    SVD otherwise, as when one part among similarities is not) gives what `split_matrix` gives
    for each matrix alone.  The odd scales are distinct, so the polar split is unique."""
    rng = np.random.default_rng(3)
    scales = np.full((40, 3), 2.5)
    if odd is not None:
        scales[7] = odd
    mats = trs_matrices(rng.normal(size=(40, 3)), rng.normal(size=(40, 4)), scales)
    rots, s, residuals = split_linear_parts(mats[:, :3, :3])
    for k, m in enumerate(mats):
        one = split_matrix(m)
        np.testing.assert_allclose(rots[k], one.rotation, atol=1e-12)
        np.testing.assert_allclose(s[k], one.scale, rtol=1e-12)
        np.testing.assert_allclose(residuals[k], one.residual, atol=1e-12)


def test_bake_mirror_flips_winding_and_transforms_normals():
    prim = _cube()
    prim.normals = np.tile([0.0, 0.0, 1.0], (8, 1))
    linear = np.diag([-1.0, 2.0, 1.0])
    baked = bake_linear(prim, linear)
    assert np.allclose(baked.positions, prim.positions * [-1, 2, 1])
    assert np.array_equal(baked.triangles, prim.triangles[:, [0, 2, 1]])
    # a triangle's geometric normal still agrees with the transformed shading normal's side
    a, b, c = (baked.positions[baked.triangles[2, i]] for i in range(3))
    before = np.cross(*(prim.positions[prim.triangles[2, 1:]] - prim.positions[prim.triangles[2, 0]]))
    after = np.cross(b - a, c - a)
    assert np.sign(after @ (np.linalg.inv(linear).T @ before)) > 0


def test_conversion_to_centimetres_y_up():
    assert np.allclose(conversion_matrix(1.0, "Y")[:3, :3], 100 * np.eye(3))
    z_up = conversion_matrix(0.01, "Z")
    assert np.allclose(z_up @ [0, 0, 1, 1], [0, 1, 0, 1])  # source +Z becomes +Y, 1 unit = 1 cm


# --- tracks ---------------------------------------------------------------------------

def test_step_and_cubicspline_evaluation():
    step = Track("translation", np.array([0.0, 1.0, 2.0]), np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float),
                 "STEP")
    assert np.allclose(evaluate(step, np.array([0.5, 1.0, 1.99, 5.0]))[:, 0], [0, 1, 1, 2])
    # Hermite with zero tangents: smoothstep between the keys
    cubic = Track("translation", np.array([0.0, 1.0]),
                  np.array([[[0, 0, 0], [0, 0, 0], [0, 0, 0]], [[0, 0, 0], [1, 0, 0], [0, 0, 0]]], float),
                  "CUBICSPLINE")
    assert evaluate(cubic, np.array([0.5]))[0, 0] == pytest.approx(0.5)
    assert evaluate(cubic, np.array([0.25]))[0, 0] == pytest.approx(3 * 0.0625 - 2 * 0.015625)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-5, 5), min_size=3, max_size=12), st.floats(1e-3, 0.5))
def test_linearize_stays_within_tolerance(values, tol):
    times = np.linspace(0, 1, len(values))
    track = Track("translation", times, np.stack([values, np.zeros(len(values)), np.zeros(len(values))], 1),
                  "CUBICSPLINE" if len(values) % 2 else "LINEAR")
    if track.interpolation == "CUBICSPLINE":
        track.values = np.stack([np.zeros_like(track.values), track.values, np.ones_like(track.values)], 1)
    grid = dense_times([track], 0, 1)
    dense = evaluate(track, grid)
    kt, kv = linearize(grid, dense, tol)
    assert kt[0] == grid[0] and kt[-1] == grid[-1]
    chord = np.stack([np.interp(grid, kt, kv[:, i]) for i in range(3)], 1)
    assert np.abs(chord - dense).max() <= tol + 1e-12


def test_rotation_linearized_by_slerp_stays_within_tolerance():
    q0, q1 = _quat([0, 1, 0], 0.0), _quat([0, 1, 0], 3.0)  # 172 degrees in one LINEAR key interval
    track = Track("rotation", np.array([0.0, 1.0]), np.stack([q0, q1]), "LINEAR")
    grid = dense_times([track], 0, 1)
    kt, kq = linearize(grid, evaluate(track, grid), 0.1, rotation=True)
    assert len(kt) > 2  # a single chord would lerp through a wrong path
    probe = np.linspace(0, 1, 101)
    truth = slerp(np.tile(q0, (101, 1)), np.tile(q1, (101, 1)), probe)
    seg = np.clip(np.searchsorted(kt, probe, side="right") - 1, 0, len(kt) - 2)
    u = (probe - kt[seg]) / (kt[seg + 1] - kt[seg])
    lerp = kq[seg] * (1 - u)[:, None] + kq[seg + 1] * u[:, None]
    lerp /= np.linalg.norm(lerp, axis=1, keepdims=True)
    angle = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(lerp * truth, 1)), 0, 1)))
    assert angle.max() < 0.2


# --- build_scene ----------------------------------------------------------------------

def _kinds(scene):
    return [n.KIND for n in iter_nodes(scene.roots)]


def test_reused_mesh_becomes_one_prototype_and_instances():
    mesh = SourceMesh("box", [_cube()])
    a = SourceNode("a", mesh=mesh)
    b = SourceNode("b", matrix=trs_matrices(np.array([[3.0, 0, 0]]), np.array([[0, 0, 0, 1.0]]),
                                            np.ones((1, 3)))[0], mesh=mesh)
    scene = build_scene(SourceScene(roots=[a, b]))
    kinds = _kinds(scene)
    assert kinds.count("Prototype") == 1 and kinds.count("Instance") == 2 and kinds.count("Geom") == 1
    assert all(i.prototype is next(n for n in iter_nodes(scene.roots) if n.KIND == "Prototype")
               for i in iter_nodes(scene.roots) if i.KIND == "Instance")
    assert not [i for i in validate(scene) if i.severity is Severity.ERROR]


def test_nonuniform_scale_is_baked_with_a_warning_naming_the_node():
    diag = Diagnostics(echo=False)
    m = np.diag([1.0, 3.0, 1.0, 1.0])
    scene = build_scene(SourceScene(roots=[SourceNode("Arm", matrix=m, mesh=SourceMesh("m", [_cube()]))]),
                        diag=diag)
    warning = next(i for i in diag.warnings if i.code == "HW-W-NONUNIFORM-SCALE")
    assert "'Arm'" in warning.message
    arm = next(n for n in iter_nodes(scene.roots) if n.name == "Arm")
    assert arm.transform.scale == pytest.approx(3 ** (1 / 3))
    geom = next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom")
    decoded = geom.geometry.decode()
    world = geom.transform.apply_points(decoded.positions) * arm.transform.scale
    assert np.ptp(world, axis=0) == pytest.approx([100, 300, 100], rel=1e-3)  # cm


def test_a_residual_is_warned_once_at_the_node_that_holds_it():
    """Descendants of a non-uniformly scaled node carry its residual to their geometry; only the
    node itself is named (a scaled root over a big scene would otherwise warn per node)."""
    diag = Diagnostics(echo=False)
    mesh = SourceMesh("m", [_cube()])
    shift = trs_matrices(np.array([[3.0, 0, 0]]), np.array([[0, 0, 0, 1.0]]), np.ones((1, 3)))[0]
    leaves = [SourceNode("leaf", mesh=mesh), SourceNode("leaf2", matrix=shift, mesh=mesh)]
    child = SourceNode("child", matrix=shift, children=leaves)
    sheared = np.eye(4)
    sheared[0, 1] = 0.5
    odd = SourceNode("odd", matrix=sheared, mesh=mesh)
    root = SourceNode("Root", matrix=np.diag([1.0, 2.0, 1.0, 1.0]), children=[child, odd])
    build_scene(SourceScene(roots=[root]), diag=diag)
    named = sorted((i.code, i.message.split("'")[1]) for i in diag.warnings)
    assert named == [("HW-W-NONUNIFORM-SCALE", "Root"), ("HW-W-SHEAR", "odd")]


def test_lights_are_numbered_capped_and_scoped():
    diag = Diagnostics(echo=False)
    roots = [SourceNode(f"L{i}", light=SourceLight(name=f"l{i}", kind="point")) for i in range(10)]
    roots.append(SourceNode("cube", mesh=SourceMesh("m", [_cube()])))
    scene = build_scene(SourceScene(roots=roots, background=(0.1, 0.2, 0.3)), diag=diag)
    lights = [n for n in iter_nodes(scene.roots) if n.KIND == "Light"]
    assert sorted(n.number for n in lights) == list(range(8))
    assert sum(i.code == "HW-W-TOO-MANY-LIGHTS" for i in diag.warnings) == 2
    env = scene.roots[0].children[-1]
    assert env.children[0].KIND == "EnvironmentProximitySphere"
    assert any(n.KIND == "Sky" for n in env.children)
    lo = np.array([0.0, 0, 0])
    assert env.children[0].radius >= np.linalg.norm(np.array([100.0, 100, 100]) - lo) / 2
    assert not [i for i in validate(scene) if i.severity is Severity.ERROR]


def test_cameras_become_teleport_targets_and_the_first_an_avatar_soul():
    roots = [SourceNode("c1", camera=SourceCamera("cam1")), SourceNode("c2", camera=SourceCamera("cam2"))]
    kinds = _kinds(build_scene(SourceScene(roots=roots)))
    assert kinds.count("TeleportTarget") == 2 and kinds.count("AvatarSoul") == 1


def test_animated_node_gets_operators_matching_the_tracks():
    q = np.stack([_quat([0, 1, 0], a) for a in (0.0, 1.5, 3.0)])
    node = SourceNode("spin", mesh=SourceMesh("m", [_cube()]), tracks=[
        Track("rotation", np.array([0.0, 1.0, 2.0]), q),
        Track("translation", np.array([0.0, 2.0]), np.array([[0, 0, 0], [1, 0, 0]], float)),
        Track("scale", np.array([0.0, 2.0]), np.array([[1, 1, 1], [2, 2, 2]], float))])
    material = SourceMaterial(base_color=(1, 0, 0, 1))
    scene = build_scene(SourceScene(roots=[node], materials=[material]))
    group = next(n for n in iter_nodes(scene.roots) if n.name == "spin")
    assert group.children[0].KIND == "PRPath"
    assert group.flags & Flags.ELE_ANI_PRESENT and group.flags & Flags.ELE_ANI_XFORM
    assert group.children[0].forward_time == 2.0
    inner = group.children[1]
    assert inner.children[0].KIND == "Scaler"
    assert not [i for i in validate(scene) if i.severity is Severity.ERROR]
    for t in np.linspace(0, 1.99, 23):
        world = world_transforms(scene, t)["spin"]
        scale = float(evaluate(node.tracks[2], np.array([t]))[0, 0])
        inner_world = world @ inner.transform.compose(anim.operator_transform(
            inner.children[0], anim.alpha(inner.children[0], t))).to_matrix()
        expected_t = evaluate(node.tracks[1], np.array([t]))[0] * 100
        assert np.allclose(inner_world[:3, 3], expected_t, atol=0.05)
        assert np.cbrt(np.linalg.det(inner_world[:3, :3])) == pytest.approx(scale, rel=1e-3)


def test_color_track_becomes_a_colorer_group():
    prim = _cube()
    prim.tracks = [Track("color", np.array([0.0, 1.0]), np.array([[1, 0, 0], [0, 0, 1]], float))]
    scene = build_scene(SourceScene(roots=[SourceNode("c", mesh=SourceMesh("m", [prim]))]))
    colorer = next(n for n in iter_nodes(scene.roots) if n.KIND == "Colorer")
    owner = next(n for n in iter_nodes(scene.roots) if children_of(n) and children_of(n)[0] is colorer)
    assert owner.flags & Flags.ELE_ANI_ATTR
    assert children_of(owner)[1].KIND == "Geom"
    assert colorer.points[0][1:] == (1.0, 0.0, 0.0) and colorer.points[-1][1:] == (0.0, 0.0, 1.0)


def test_lod_levels_coarsest_first_with_decreasing_distances():
    fine = SourceNode("fine", mesh=SourceMesh("fine", [_cube()]), lod_coverage=[0.5, 0.2])
    fine.lod_levels = [SourceNode("coarse", mesh=SourceMesh("coarse", [_cube()]))]
    scene = build_scene(SourceScene(roots=[fine]))
    lod = next(n for n in iter_nodes(scene.roots) if n.KIND == "LOD")
    group = next(n for n in iter_nodes(scene.roots) if children_of(n) and children_of(n)[0] is lod)
    assert [c.name for c in group.children[1:]] == ["coarse", "fine"]
    assert list(lod.distances) == sorted(lod.distances, reverse=True)
    assert len(lod.distances) == len(group.children) - 1  # one per level, as validation wants
    assert anim.lod_child(lod.distances, 1.0, len(group.children)) == 2          # near: fine
    assert anim.lod_child(lod.distances, lod.distances[1] * 1.01, len(group.children)) == 1
    assert anim.lod_child(lod.distances, lod.distances[0] * 2, len(group.children)) == 0


def test_z_up_source_keeps_where_cameras_and_lights_look():
    turn = trs_matrices(np.array([[1.0, 2.0, 3.0]]), _quat([1, 1, 0], 0.9)[None], np.ones((1, 3)))[0]
    cam = SourceNode("cam", matrix=turn, camera=SourceCamera("c"))
    lamp = SourceNode("lamp", matrix=turn, light=SourceLight("l", kind="spot"))
    scene = build_scene(SourceScene(roots=[cam, lamp], up_axis="Z", meters_per_unit=0.01))
    conv = conversion_matrix(0.01, "Z")
    want_forward = conv[:3, :3] @ (turn[:3, :3] @ [0, 0, -1])
    want_position = (conv @ turn)[:3, 3]
    for kind in ("TeleportTarget", "AvatarSoul", "Light"):
        stack = [(scene.roots[0], np.eye(4))]
        while stack:
            node, parent = stack.pop()
            world = parent @ (node.transform.to_matrix() if hasattr(node, "transform") else np.eye(4))
            if node.KIND == kind:
                forward = world[:3, :3] @ [0, 0, -1]
                assert np.allclose(forward / np.linalg.norm(forward),
                                   want_forward / np.linalg.norm(want_forward), atol=1e-6)
                assert np.allclose(world[:3, 3], want_position, atol=1e-6)
                break
            stack.extend((c, world) for c in children_of(node))
        else:
            pytest.fail(f"no {kind}")


def test_animated_nonuniform_scale_is_approximated_and_reported():
    diag = Diagnostics(echo=False)
    node = SourceNode("stretch", mesh=SourceMesh("m", [_cube()]), tracks=[
        Track("scale", np.array([0.0, 1.0]), np.array([[1, 1, 1], [1, 8, 1]], float))])
    scene = build_scene(SourceScene(roots=[node]), diag=diag)
    assert "HW-W-ANIMATED-NONUNIFORM-SCALE" in {i.code for i in diag.warnings}
    scaler = next(n for n in iter_nodes(scene.roots) if n.KIND == "Scaler")
    assert scaler.points[-1][1] == pytest.approx(2.0, rel=1e-3)  # cube root of 1 x 8 x 1


def test_a_clip_of_one_instant_poses_the_node():
    node = SourceNode("held", mesh=SourceMesh("m", [_cube()]), tracks=[
        Track("translation", np.array([0.0]), np.array([[0.0, 2.0, 0.0]]))])
    scene = build_scene(SourceScene(roots=[node]))
    held = next(n for n in iter_nodes(scene.roots) if n.name == "held")
    assert held.transform.translation == pytest.approx((0.0, 200.0, 0.0))
    assert not any(n.KIND == "PPath" for n in iter_nodes(scene.roots))


def _textured_scene(texcoords: list[np.ndarray], wrap: str = "repeat"):
    """One cube mesh per texcoords array, all drawn with one texture; the scene and warnings."""
    from hwtool.importers.scenebuild_source import SourceTexture
    nodes = []
    for i, uv in enumerate(texcoords):
        prim = _cube()
        prim.material, prim.texcoords = 0, uv
        nodes.append(SourceNode(f"n{i}", mesh=SourceMesh(f"m{i}", [prim])))
    diag = Diagnostics(echo=False)
    scene = build_scene(SourceScene(roots=nodes, materials=[SourceMaterial(texture=0)],
                                    textures=[SourceTexture("t", b"\x89PNG", wrap_s=wrap, wrap_t=wrap)]),
                        diag=diag)
    return scene, {i.code for i in diag.warnings}


def _sampled_by_source_vertex(scene, mesh_name: str) -> np.ndarray:
    """The Geom's decoded texture coordinates times the Texture's scale, in _cube's vertex order."""
    from hwtool.compress.geom import decode_geom
    texture = next(n for n in iter_nodes(scene.roots) if n.KIND == "Texture")
    geom = next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom" and n.name == mesh_name)
    decoded = decode_geom(geom)
    corner = np.rint((decoded.positions - decoded.positions.min(0)) / np.ptp(decoded.positions, 0))
    order = np.lexsort((corner[:, 2], corner[:, 1], corner[:, 0]))  # _cube's x-major order
    assert len(order) == 8
    return decoded.texcoords[order] * (texture.scale_s, texture.scale_t)


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror"])
def test_texcoords_beyond_the_stream_range_are_kept_by_the_texture_scale(wrap):
    """UVs spanning 0..6 (Khronos BoxTextured, tiling floors): stored divided by a power of
    two, the Texture's scale multiplies them back; shared by a mesh with 0..1 UVs."""
    corners = _cube().positions
    wide = np.column_stack([6.0 * corners[:, 0] - 0.25 * corners[:, 2], 5.5 * corners[:, 1] + 0.125])
    narrow = corners[:, :2] * 0.75
    scene, warnings = _textured_scene([wide, narrow], wrap)
    assert "HW-W-TEXCOORD-RANGE" not in warnings
    texture = next(n for n in iter_nodes(scene.roots) if n.KIND == "Texture")
    assert (texture.scale_s, texture.scale_t) == (8.0, 8.0)
    for name, want in (("m0", wide), ("m1", narrow)):
        np.testing.assert_allclose(_sampled_by_source_vertex(scene, name), want, atol=2.0 ** -12)
    assert not [i for i in validate(scene) if i.severity is Severity.ERROR]


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror"])
def test_texcoords_past_the_largest_scale_move_as_the_wrap_mode_allows(wrap):
    corners = _cube().positions
    far = np.column_stack([40000.0 + 0.9 * corners[:, 0], 0.5 * corners[:, 1]])
    scene, warnings = _textured_scene([far], wrap)
    assert "HW-W-TEXCOORD-RANGE" not in warnings
    got = _sampled_by_source_vertex(scene, "m0")
    np.testing.assert_allclose(got[:, 1], far[:, 1], atol=2.0 ** -12)  # v fits: untouched
    if wrap == "clamp":  # u > 1 shows the edge texel
        np.testing.assert_allclose(got[:, 0], 1.0, atol=2.0 ** -12)
    else:  # shifted by whole repeats (repeat) or an even number of them (mirror)
        period = 2.0 if wrap == "mirror" else 1.0
        offset = far[:, 0] - got[:, 0]
        assert np.abs(offset - period * np.rint(offset / period)).max() < 2.0 ** -12
        assert np.abs(got[:, 0]).max() < 2.0


def test_texcoords_spanning_more_than_the_largest_scale_are_clamped_with_a_warning():
    corners = _cube().positions
    _, warnings = _textured_scene([np.column_stack([7.0e4 * corners[:, 0], corners[:, 1]])])
    assert "HW-W-TEXCOORD-RANGE" in warnings


def test_huge_transforms_and_spans_do_not_overflow():
    """A 1e200 transform is factored, and a 1e300 box measured, without a float overflow."""
    with np.errstate(all="raise"):
        similarity = split_matrix(np.diag([2e200, 2e200, 2e200, 1.0]))
        stretched = split_matrix(np.diag([1e200, 2e200, 3e200, 1.0]))
        assert span_length([0, 0, 0], [3e300, 4e300, 0]) == pytest.approx(5e300)
    assert similarity.scale == pytest.approx(2e200) and np.allclose(similarity.residual, np.eye(3))
    assert stretched.scale == pytest.approx(6 ** (1 / 3) * 1e200)
    assert np.allclose(np.diag(stretched.residual), np.array([1, 2, 3]) / 6 ** (1 / 3))


def test_a_chain_deeper_than_max_depth_is_refused_before_it_is_written():
    """A source chain of nodes nests one group per node under the HRoot; past `--max-depth`
    (as the .hwb/.hwt readers count it) the build is HW-E-LIMIT-DEPTH, so no file is written
    that no reader would accept."""
    from hwtool.errors import LimitError
    from hwtool.options import ConvertOptions, Limits

    def chain(n):
        node = SourceNode(name=f"n{n - 1}")
        for i in range(n - 2, -1, -1):
            node = SourceNode(name=f"n{i}", children=[node])
        return SourceScene(name="s", roots=[node])

    limits = Limits(max_depth=40)
    scene = build_scene(chain(40), ConvertOptions(limits=limits), Diagnostics(echo=False))
    assert max(d for _, d in preorder(scene)) == 40          # deepest group exactly at the limit
    with pytest.raises(LimitError) as caught:
        build_scene(chain(41), ConvertOptions(limits=limits), Diagnostics(echo=False))
    assert caught.value.code == "HW-E-LIMIT-DEPTH" and "'n40'" in caught.value.one_line()
