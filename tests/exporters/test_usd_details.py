"""USD export details that must survive .hwb -> USD -> .hwb: vertex colours of line and point
Geoms, the spot exponent (spec 8.4, 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwtool.api import read_scene
from hwtool.compress.encoder import encode_mesh
from hwtool.diagnostics import Diagnostics
from hwtool.exporters import usd
from hwtool.model import GenOri, Geom, Group, HRoot, Light, LightType, Scene, children_of
from importers.scene_helpers import walk

pxr = pytest.importorskip("pxr")


def _geom(name, positions, **kind) -> Geom:
    enc = encode_mesh(np.asarray(positions, dtype=np.float64), **kind)
    return Geom(name=name, transform=GenOri(translation=tuple(enc.center), scale=enc.scale), geometry=enc.geometry)



def test_line_and_point_colours_round_trip(tmp_path):
    from pxr import Usd, UsdGeom

    rng = np.random.default_rng(3)
    pts = rng.uniform(-10, 10, (8, 3))
    colors = rng.uniform(0, 1, (8, 3))
    lines = _geom("wire", pts, lines=np.array([(0, 1), (1, 2), (2, 3), (4, 5), (6, 7)]), colors=colors)
    dots = _geom("dots", pts, points=np.arange(8), colors=colors)
    scene = Scene([HRoot(name="colours", children=[Group(name="g", children=[lines, dots])])])
    path = tmp_path / "colours.usda"
    usd.write(scene, path, None, Diagnostics(echo=False))
    stage = Usd.Stage.Open(str(path))
    for prim in stage.Traverse():
        if prim.GetTypeName() not in ("BasisCurves", "Points"):
            continue
        gprim = UsdGeom.PointBased(prim)
        written = np.array(gprim.GetPointsAttr().Get(), dtype=np.float64)
        shown = np.array(UsdGeom.Gprim(prim).GetDisplayColorPrimvar().Get(), dtype=np.float64)
        assert UsdGeom.Gprim(prim).GetDisplayColorPrimvar().GetInterpolation() == UsdGeom.Tokens.vertex
        assert shown.shape == written.shape
        for p, c in zip(written, shown):   # each point carries the colour of the vertex it is
            k = int(np.argmin(np.linalg.norm(pts - p, axis=1)))
            assert np.abs(c - colors[k]).max() < 2 / 255, prim.GetName()
    back = read_scene(path, None, Diagnostics(echo=False))
    for geom in (n for n in walk(back) if isinstance(n, Geom)):
        decoded = geom.geometry.decode()
        assert decoded.colors is not None, geom.name
        world = geom.transform.apply_points(decoded.positions)
        for p, c in zip(world, decoded.colors):
            k = int(np.argmin(np.linalg.norm(pts - p, axis=1)))
            assert np.abs(np.asarray(c)[:3] - colors[k]).max() < 3 / 255, geom.name


@pytest.mark.parametrize("exponent", [0.0, 8.0, 32.0, 128.0])
def test_spot_exponent_round_trips(tmp_path, exponent):
    from pxr import Usd, UsdLux

    spot = Light(name="spot", light_type=LightType.SPOT, angle=0.5, exponent=exponent)
    scene = Scene([HRoot(name="lit", children=[Group(name="lamp", children=[spot]),
                                               _geom("dot", [(0, 0, 0), (1, 0, 0), (0, 1, 0)],
                                                     triangles=np.array([(0, 1, 2)]))])])
    path = tmp_path / "lit.usda"
    usd.write(scene, path, None, Diagnostics(echo=False))
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.GetTypeName() == "SphereLight")
    assert UsdLux.ShapingAPI(prim).GetShapingFocusAttr().Get() == pytest.approx(exponent)
    assert UsdLux.ShapingAPI(prim).GetShapingConeAngleAttr().Get() == pytest.approx(math.degrees(0.5), rel=1e-6)
    back = next(n for n in walk(read_scene(path, None, Diagnostics(echo=False))) if isinstance(n, Light))
    assert back.light_type == LightType.SPOT and back.angle == pytest.approx(0.5, rel=1e-6)
    assert back.exponent == pytest.approx(exponent, abs=1e-6)


def test_tloop_frames_come_back_as_a_tloop(tmp_path):
    """A TLoop's frames are written as visibility samples; the importer makes them a TLoop again
    (spec 7.10): the same frame drawn at every time checked (was: the frames hidden at time 0 were
    dropped)."""
    from exporters import reference, scenes
    from hwtool.model import TLoop

    path = tmp_path / "showcase.usda"
    original = scenes.showcase()
    usd.write(original, path, None, Diagnostics(echo=False))
    diag = Diagnostics(echo=False)
    back = read_scene(path, None, diag)
    loops = [n for n in walk(back) if isinstance(n, TLoop)]
    assert len(loops) == 1 and loops[0].forward_time == pytest.approx(1.0, rel=1e-6)
    assert "HW-W-USD-VISIBILITY" not in {i.code for i in diag.issues}
    for t in (0.0, 0.3, 0.5, 0.52, 0.9, 1.2, 1.7, 2.4, 2.95):
        want = {k for k in reference.drawn_geoms(original, t) if k.startswith("frame")}
        got = {k for k in reference.drawn_geoms(back, t) if k.startswith("frame")}
        assert got == want, t


def test_a_switched_off_light_comes_back_switched_off(tmp_path):
    """The export writes a light that is off as an invisible prim; the importer keeps it, off
    (spec 8.4 on/off), instead of dropping it as an invisible prim."""
    lights = [Light(name="on", light_type=LightType.LOCAL, color=(0.5, 0.5, 0.5)),
              Light(name="off", light_type=LightType.DIRECTIONAL, enabled=False, number=1)]
    scene = Scene([HRoot(name="lit", children=[Group(name="lamps", children=lights),
                                               _geom("dot", [(0, 0, 0), (1, 0, 0), (0, 1, 0)],
                                                     triangles=np.array([(0, 1, 2)]))])])
    path = tmp_path / "lit.usda"
    usd.write(scene, path, None, Diagnostics(echo=False))
    back = {n.name: n for n in walk(read_scene(path, None, Diagnostics(echo=False))) if isinstance(n, Light)}
    assert sorted(back) == ["off", "on"]
    assert back["on"].enabled and not back["off"].enabled
    assert back["off"].light_type == LightType.DIRECTIONAL


def test_lod_switch_distances_round_trip(tmp_path):
    """The LOD operator's distances go out in customData and come back (spec 7.13): the same level
    is shown at every viewer distance (was: distances re-derived from halving screen coverages)."""
    from exporters import scenes
    from hwtool.model import LOD
    from hwtool.model import animation as anim

    path = tmp_path / "showcase.usda"
    original = scenes.showcase()
    usd.write(original, path, None, Diagnostics(echo=False))
    back = read_scene(path, None, Diagnostics(echo=False))

    def levels(scene):
        group = next(n for n in walk(scene) if children_of(n) and isinstance(children_of(n)[0], LOD))
        kids = children_of(group)
        return kids[0].distances, [k.name for k in kids]

    (want, want_kids), (got, got_kids) = levels(original), levels(back)
    assert got == want
    for d in (0.0, 100.0, 799.0, 801.0, 4999.0, 5001.0, 1e6):
        # children: the LOD, the coarse level, the fine one, on both sides
        assert anim.lod_child(got, d, len(got_kids)) == anim.lod_child(want, d, len(want_kids)), d
    assert len(got_kids) == len(want_kids) == 3 and got_kids[1].endswith("LOD1")


@pytest.mark.parametrize("wrap_s,wrap_t", [("CLAMP", "MIRROR"), ("REPEAT", "CLAMP")])
def test_texture_wrap_modes_round_trip(tmp_path, wrap_s, wrap_t):
    """Texture wrap modes (spec 9.1) as UsdUVTexture wrapS/wrapT, and back (were: always repeat)."""
    from pxr import Usd, UsdShade

    from exporters import scenes
    from hwtool.model import Texture, TextureWrap

    quad = encode_mesh(np.array([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], dtype=np.float64),
                       np.array([(0, 1, 2), (0, 2, 3)]),
                       texcoords=np.array([(0, 0), (2, 0), (2, 2), (0, 2)], dtype=np.float64))
    geom = Geom(name="quad", transform=GenOri(translation=tuple(quad.center), scale=quad.scale),
                geometry=quad.geometry, texture_index=1)
    texture = Texture(name="checker", index=1, image=scenes.checker_png(), wrap_s=TextureWrap[wrap_s],
                      wrap_t=TextureWrap[wrap_t])
    path = tmp_path / "wrap.usda"
    usd.write(Scene([HRoot(name="w", children=[texture, Group(name="g", children=[geom])])]), path, None,
              Diagnostics(echo=False))
    stage = Usd.Stage.Open(str(path))
    reader = next(UsdShade.Shader(p) for p in stage.Traverse() if p.GetName() == "Texture")
    assert reader.GetInput("wrapS").Get() == wrap_s.lower() and reader.GetInput("wrapT").Get() == wrap_t.lower()
    back = [n for n in walk(read_scene(path, None, Diagnostics(echo=False))) if isinstance(n, Texture)]
    assert [(t.wrap_s, t.wrap_t) for t in back] == [(TextureWrap[wrap_s], TextureWrap[wrap_t])]
