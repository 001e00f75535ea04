"""The world at time t: animation operators, switches, LOD, instances, viewpoints (spec 7.1-7.13, 8.1-8.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwtool.model import (LOD, AvatarSoul, Colorer, Flags, GenOri, Group, HRoot, Instance, Movie, Opacator,
                          PPath, Prototype, RPath, Scaler, Scene, TeleportTarget, Text, TLoop, Waveform)
from hwtool.model.enums import AvatarCenter
from hwtool.preview.camera import NOMINAL_EYE_HEIGHT, NOMINAL_SCREEN_DISTANCE, Camera
from hwtool.preview.evaluate import Evaluator

from preview_scenes import geom, placed, quad_arrays, world

ANIMATED = Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM
ATTR = Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_ATTR


def _mesh(frame, name):
    found = [m for m in frame.meshes if m.name.endswith(name)]
    assert len(found) == 1, [m.name for m in frame.meshes]
    return found[0]


def test_ppath_moves_its_group_relative_to_the_first_point():
    q = geom(quad_arrays(), name="q")
    path = PPath(points=[(0, 1, 1, 1), (0.5, 11, 1, 1), (1, 1, 21, 1)], forward_time=2.0,
                 waveform=Waveform.ONE_SHOT_FORWARD)
    ev = Evaluator(world(Group(name="mover", flags=ANIMATED, children=[path, q])))
    base = _mesh(ev.frame(0.0), "q").positions
    for t, offset in ((0.0, (0, 0, 0)), (0.5, (5, 0, 0)), (1.0, (10, 0, 0)), (1.5, (5, 10, 0)),
                      (2.0, (0, 20, 0)), (7.0, (0, 20, 0))):
        moved = _mesh(ev.frame(t), "q").positions
        assert np.allclose(moved - base, offset, atol=1e-9), t


def test_rpath_and_scaler_compose_into_the_group_transform():
    q = geom(quad_arrays(), name="q")
    half_turn = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))  # 90 degrees about Z
    rpath = RPath(points=[(0, 0, 0, 0, 1), (1, *half_turn)], forward_time=1.0, waveform=Waveform.ONE_SHOT_FORWARD)
    scaler = Scaler(points=[(0, 1.0), (1, 3.0)], forward_time=1.0, waveform=Waveform.ONE_SHOT_FORWARD)
    inner = Group(name="scaled", flags=ANIMATED, children=[scaler, q])
    outer = Group(name="turned", flags=ANIMATED, transform=GenOri(translation=(100, 0, 0)), children=[rpath, inner])
    ev = Evaluator(world(outer))
    p0 = _mesh(ev.frame(0.0), "q").positions - (100, 0, 0)
    p1 = _mesh(ev.frame(1.0), "q").positions - (100, 0, 0)
    rotated_scaled = np.stack([-p0[:, 1], p0[:, 0], p0[:, 2]], axis=1) * 3.0
    assert np.allclose(p1, rotated_scaled, atol=1e-4)


def test_colorer_and_opacator_drive_writable_geometry_only():
    free = geom(quad_arrays(), name="free", color=(1, 1, 1))
    locked = geom(quad_arrays(), name="locked", color=(0.2, 0.3, 0.4))
    locked.flags = Flags.WRITE_DISABLED
    colorer = Colorer(points=[(0, 1, 0, 0), (1, 0, 0, 1)], forward_time=4.0)
    opacator = Opacator(points=[(0, 1.0), (1, 0.0)], forward_time=4.0)
    tree = Group(name="fade", flags=ATTR, children=[opacator,
                 Group(name="tint", flags=ATTR, children=[colorer, free, locked])])
    ev = Evaluator(world(tree))
    frame = ev.frame(1.0)
    assert np.allclose(_mesh(frame, "free").color, (0.75, 0, 0.25))
    assert math.isclose(_mesh(frame, "free").opacity, 0.75)
    assert np.allclose(_mesh(frame, "locked").color, (0.2, 0.3, 0.4), atol=1e-6)
    assert _mesh(frame, "locked").opacity == 1.0


def test_tloop_shows_one_child_chosen_by_alpha():
    kids = [geom(quad_arrays(), name=f"k{i}") for i in range(4)]
    loop = TLoop(forward_time=3.0, waveform=Waveform.LOOP_FORWARD)
    ev = Evaluator(world(Group(name="flip", flags=Flags.ELE_ANI_PRESENT, children=[loop, *kids])))
    shown = [[m.name.rsplit("/", 1)[1] for m in ev.frame(t).meshes] for t in (0.0, 1.0, 2.0, 2.9, 3.0)]
    assert shown == [["k0"], ["k1"], ["k2"], ["k3"], ["k0"]]


def test_lod_picks_its_child_from_the_viewers_distance():
    coarse, fine = geom(quad_arrays(), name="coarse"), geom(quad_arrays(), name="fine")
    lod = LOD(distances=(1000.0, 100.0))
    scene = world(Group(name="lod", flags=Flags.ELE_ANI_PRESENT, transform=GenOri(translation=(0, 0, -50)),
                        children=[lod, coarse, fine]))
    ev = Evaluator(scene)

    def names(z):
        return [m.name.rsplit("/", 1)[1] for m in ev.frame(0.0, Camera(eye=(0.0, 0.0, z))).meshes]

    assert names(0.0) == ["fine"]          # 50 away: nearer than 100
    assert names(500.0) == ["coarse"]      # 550: between 100 and 1000
    assert names(2000.0) == []             # beyond the first distance: nothing
    assert [m.name.rsplit("/", 1)[1] for m in ev.frame(0.0, None).meshes] == ["fine"]


def test_lod_distance_is_in_the_lods_parents_units():
    coarse, fine = geom(quad_arrays(), name="coarse"), geom(quad_arrays(), name="fine")
    lod = LOD(distances=(1000.0, 100.0))
    scaled = Group(name="lod", flags=Flags.ELE_ANI_PRESENT, transform=GenOri(scale=10.0),
                   children=[lod, coarse, fine])
    ev = Evaluator(world(scaled))
    names = [m.name.rsplit("/", 1)[1] for m in ev.frame(0.0, Camera(eye=(0.0, 0.0, 500.0))).meshes]
    assert names == ["fine"]  # 500 cm is 50 of the group's units


def test_movie_shows_the_frame_of_its_alpha():
    import io
    from PIL import Image

    def png(rgb):
        buffer = io.BytesIO()
        Image.new("RGB", (4, 2), rgb).save(buffer, format="PNG")
        return buffer.getvalue()

    movie = Movie(frames=(png((255, 0, 0)), png((0, 255, 0)), png((0, 0, 255))), forward_time=2.0,
                  waveform=Waveform.ONE_SHOT_FORWARD)
    ev = Evaluator(world(Group(name="screen", flags=Flags.ELE_ANI_PRESENT, children=[movie])))
    for t, rgb in ((0.0, (1, 0, 0)), (1.0, (0, 1, 0)), (2.0, (0, 0, 1))):
        frame = ev.frame(t)
        (mesh,) = frame.meshes
        assert np.ptp(mesh.positions[:, 0]) == 4 and np.ptp(mesh.positions[:, 1]) == 2
        assert np.allclose(frame.textures[mesh.texture].pixels[0, 0, :3], rgb)


def test_instances_draw_the_prototype_with_their_arguments():
    slot = geom(quad_arrays(), name="slot")
    proto = Prototype(name="proto", children=[Group(name="holder", transform=GenOri(translation=(5, 0, 0)),
                                                    children=[slot])], parameters=[slot])
    arg1 = geom(quad_arrays(2.0), name="small")
    arg2 = geom(quad_arrays(4.0), name="big")
    inst1 = Instance(name="i1", prototype=proto, transform=GenOri(translation=(100, 0, 0)), children=[arg1])
    inst2 = Instance(name="i2", prototype=proto, transform=GenOri(translation=(200, 0, 0)), children=[arg2])
    ev = Evaluator(world(proto, inst1, inst2))
    meshes = ev.frame(0.0).meshes
    assert len(meshes) == 2  # the prototype itself is not drawn
    centers = sorted(float(m.positions[:, 0].mean()) for m in meshes)
    assert np.allclose(centers, [105, 205], atol=1e-3)
    widths = sorted(float(np.ptp(m.positions[:, 0])) for m in meshes)
    assert np.allclose(widths, [2, 4], atol=1e-3)


def test_text_becomes_a_textured_quad_with_a_real_font():
    ev = Evaluator(world(Text(name="label", text="Hi", height=10.0, color=(1, 0, 0))))
    frame = ev.frame(0.0)
    (mesh,) = frame.meshes
    mask = frame.textures[mesh.texture].pixels[..., 3]
    assert 0.05 < mask.mean() < 0.6 and mask.max() == 1.0  # glyph coverage, not a filled box
    partial = (mask > 0) & (mask < 1)
    assert partial.any()  # anti-aliased edges from FreeType
    assert mesh.positions[:, 1].max() > 5.0  # cap height above the baseline, in em units


@pytest.mark.parametrize("center, offset", [(AvatarCenter.HEAD, (0, 0, 0)),
                                            (AvatarCenter.FEET, (0, NOMINAL_EYE_HEIGHT, 0)),
                                            (AvatarCenter.GODS_EYE, (0, 0, NOMINAL_SCREEN_DISTANCE))])
def test_viewpoint_centre_modes_place_the_eye(center, offset):
    turn = GenOri.from_axis_angle((0, 1, 0), math.pi / 2, translation=(10, 20, 30), scale=2.0)
    soul = AvatarSoul(name="me", center=center, transform=turn)
    ev = Evaluator(world(placed(soul, (1000, 0, 0))))
    (vp,) = ev.viewpoints(0.0)
    cam = vp.camera()
    expected = np.array([1010, 20, 30]) + np.array(turn.apply_vector(offset))  # translation + scale * R offset
    assert np.allclose(cam.eye, expected, atol=1e-6)
    assert np.allclose(cam.forward(), (-1, 0, 0), atol=1e-6)  # -Z turned 90 degrees about +Y
    assert cam.scale == pytest.approx(2.0)


def test_animated_viewpoint_follows_its_group():
    target = TeleportTarget(name="ride")
    path = PPath(points=[(0, 0, 0, 0), (1, 100, 0, 0)], forward_time=1.0, waveform=Waveform.ONE_SHOT_FORWARD)
    ev = Evaluator(world(Group(name="cart", flags=ANIMATED, children=[path, target])))
    assert np.allclose(ev.viewpoints(0.25)[0].camera().eye, (25, 0, 0))


def test_roots_are_placed_relative_to_the_viewers_root():
    a = HRoot(name="a", position="1 ly, 0, 0", children=[TeleportTarget(name="here")])
    b = HRoot(name="b", position="1 ly, 0, 300.25", children=[geom(quad_arrays(), name="q")])
    ev = Evaluator(Scene([a, b]))
    camera = ev.viewpoints(0.0)[0].camera()
    (mesh,) = ev.frame(0.0, camera).meshes
    assert np.allclose(mesh.positions.mean(axis=0), (0, 0, 300.25), atol=1e-3)


def test_deep_chains_are_walked_without_recursion_and_capped():
    from hwtool.diagnostics import Diagnostics
    from hwtool.options import ConvertOptions, Limits

    leaf = geom(quad_arrays(), name="leaf")
    node = leaf
    for _ in range(3000):
        node = Group(children=[node], transform=GenOri(translation=(0.01, 0, 0)))
    ev = Evaluator(world(node))
    (mesh,) = ev.frame(0.0).meshes
    assert np.isclose(mesh.positions[:, 0].mean(), 30.0, atol=1e-3)
    assert "more..." in mesh.name  # the path is shortened in the middle
    diag = Diagnostics(echo=False)
    capped = Evaluator(world(node), options=ConvertOptions(limits=Limits(max_depth=1000)), diag=diag)
    assert capped.frame(0.0).meshes == [] and [i.code for i in diag.warnings] == ["HW-W-PREVIEW-DEPTH"]


def test_hostile_text_is_cut_and_rendered_at_bounded_size():
    from hwtool.diagnostics import Diagnostics
    from hwtool.preview.flat import MAX_MASK_PIXELS

    diag = Diagnostics(echo=False)
    ev = Evaluator(world(Text(name="essay", text="HoloWeb " * 5000, height=10.0)), diag=diag)
    frame = ev.frame(0.0)
    pixels = frame.textures[frame.meshes[0].texture].pixels
    assert max(pixels.shape[:2]) <= MAX_MASK_PIXELS + 4
    assert [i.code for i in diag.warnings] == ["HW-W-TEXT-LONG"]


def test_texture_scale_multiplies_the_stream_texture_coordinates():
    """A Texture's scale_s/scale_t (hwtool's texture matrix, spec 9.1) reach the rasterizer."""
    import io
    from PIL import Image

    from hwtool.model import Texture

    buffer = io.BytesIO()
    Image.new("RGB", (2, 2), (255, 255, 255)).save(buffer, format="PNG")
    uv = np.array([[-0.5, -0.25], [0.5, -0.25], [0.5, 0.75], [-0.5, 0.75]])
    q = geom(quad_arrays(), name="q", texcoords=uv, texture_index=1)
    for scale, want in (((1.0, 1.0), uv), ((8.0, 2.0), uv * (8.0, 2.0))):
        tex = Texture(name="t", index=1, image=buffer.getvalue(), scale_s=scale[0], scale_t=scale[1])
        mesh = _mesh(Evaluator(world(tex, q)).frame(0.0), "q")
        assert mesh.texture >= 0
        assert np.allclose(np.sort(mesh.texcoords, axis=0), np.sort(want, axis=0), atol=2.0 ** -11)
