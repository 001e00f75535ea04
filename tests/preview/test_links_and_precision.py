"""Links loaded by proximity (spec 8.9) and high-resolution roots light-years out (spec 4.1, 6.4.1)."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.api import write_scene
from hwtool.diagnostics import Diagnostics
from hwtool.model import GenOri, HRoot, Link, LoadPolicy, Scene, TeleportTarget, UniverseCoord
from hwtool.options import ConvertOptions, Limits
from hwtool.preview.camera import Camera
from hwtool.preview.evaluate import Evaluator
from hwtool.preview.session import Previewer

from preview_scenes import box_arrays, geom, placed, quad_arrays, sphere_arrays, world


def _link(uri, at=(0.0, 0.0, 0.0), radius=500.0, policy=LoadPolicy.PROXIMITY):
    return Link(uri=uri, radius=radius, load_policy=policy, transform=GenOri(translation=at))


def _names(frame):
    return sorted(m.name.rsplit("/", 1)[-1] for m in frame.meshes)


@pytest.fixture
def linked_dir(tmp_path):
    child = Scene([HRoot(name="child", position="0, 50, 0", children=[geom(quad_arrays(), name="payload")])])
    write_scene(child, tmp_path / "child.hwb")
    return tmp_path


def test_linked_file_loads_within_its_radius_at_the_link(linked_dir):
    parent = world(_link("child.hwb", at=(1000.0, 0.0, 0.0)))
    write_scene(parent, linked_dir / "parent.hwb")
    ev = Evaluator(parent, source=linked_dir / "parent.hwb")
    assert _names(ev.frame(0.0, Camera(eye=(0.0, 0.0, 0.0)))) == []          # 1000 away, radius 500
    frame = ev.frame(0.0, Camera(eye=(800.0, 0.0, 0.0)))
    assert _names(frame) == ["payload"]
    # the child's HRoot universe coordinate became a translation relative to the link
    assert np.allclose(frame.meshes[0].positions.mean(axis=0), (1000, 50, 0), atol=1e-3)


def test_immediate_links_load_without_a_viewer(linked_dir):
    ev = Evaluator(world(_link("child.hwb", policy=LoadPolicy.IMMEDIATE)), source=linked_dir / "parent.hwb")
    assert _names(ev.frame(0.0, None)) == ["payload"]


@pytest.mark.parametrize("uri, code", [("missing.hwb", "HW-W-REF-MISSING"), ("../outside.hwb", "HW-W-REF-OUTSIDE"),
                                       ("http://example.org/x.hwb", "HW-W-REF-NETWORK")])
def test_unusable_link_targets_warn_and_draw_nothing(linked_dir, uri, code):
    (linked_dir.parent / "outside.hwb").write_bytes((linked_dir / "child.hwb").read_bytes())
    diag = Diagnostics(echo=False)
    ev = Evaluator(world(_link(uri)), source=linked_dir / "parent.hwb", diag=diag)
    assert _names(ev.frame(0.0, Camera(eye=(0.0, 0.0, 0.0)))) == []
    assert [i.code for i in diag.warnings] == [code]


def test_outside_target_loads_with_allow_external(linked_dir):
    sub = linked_dir / "sub"
    sub.mkdir()
    ev = Evaluator(world(_link("../child.hwb")), source=sub / "parent.hwb",
                   options=ConvertOptions(allow_external=True))
    assert _names(ev.frame(0.0, Camera(eye=(0.0, 0.0, 0.0)))) == ["payload"]


def test_link_cycles_and_depth_are_guarded(tmp_path):
    a = world(geom(quad_arrays(), name="in_a"), _link("b.hwb"))
    b = world(geom(quad_arrays(), name="in_b"), _link("a.hwb"))
    write_scene(a, tmp_path / "a.hwb")
    write_scene(b, tmp_path / "b.hwb")
    diag = Diagnostics(echo=False)
    ev = Evaluator(a, source=tmp_path / "a.hwb", diag=diag)
    # a -> b -> a: the second a is the file we started from, loaded once more, then refused
    frame = ev.frame(0.0, Camera(eye=(0.0, 0.0, 0.0)))
    assert _names(frame).count("in_b") >= 1 and "HW-W-LINK-CYCLE" in [i.code for i in diag.warnings]
    chain = [world(geom(quad_arrays(), name=f"level{i}"), _link(f"c{i + 1}.hwb")) for i in range(5)]
    for i, scene in enumerate(chain):
        write_scene(scene, tmp_path / f"c{i}.hwb")
    diag = Diagnostics(echo=False)
    options = ConvertOptions(limits=Limits(max_link_depth=2))
    ev = Evaluator(chain[0], source=tmp_path / "c0.hwb", options=options, diag=diag)
    assert _names(ev.frame(0.0, Camera(eye=(0.0, 0.0, 0.0)))) == ["level0", "level1", "level2"]
    assert "HW-W-LINK-DEPTH" in [i.code for i in diag.warnings]


def _far_world(origin: UniverseCoord, offset: UniverseCoord) -> Scene:
    """A camera root at `origin` and the geometry's root at `origin` + `offset` (exact integers)."""
    p, t, n = sphere_arrays(30.0)
    ball = geom((p, t), normals=n, name="ball", color=(0.9, 0.5, 0.2))
    box = geom(box_arrays((200.0, 5.0, 200.0)), name="floor", color=(0.4, 0.6, 0.4))
    target = TeleportTarget(name="eye", transform=GenOri.from_axis_angle((1, 0, 0), -0.3,
                                                                          translation=(0.0, 80.0, 250.0)))
    return Scene([HRoot(name="viewer", position=origin, children=[target]),
                  HRoot(name="stuff", position=origin + offset,
                        children=[placed(ball, (0.0, 30.0, 0.0)), placed(box, (0.0, -2.5, 0.0))])])


def test_roots_light_years_out_render_exactly_as_at_the_origin():
    """Viewer root at 10 ly and geometry root 30.3 cm from it: the same picture as at the origin.

    A float64 holds 10 ly in centimetres only to 128 cm, so any float arithmetic on
    the absolute positions would move the objects visibly.
    """
    offset = UniverseCoord.parse("30.3 cm, 2.5 cm, -15.5 cm")
    far_origin = UniverseCoord.parse("10 ly, -10 ly, 10 ly")
    pictures = []
    for origin in (UniverseCoord(), far_origin):
        shot = Previewer(_far_world(origin, offset)).shot(0.0, 160, 120, samples=4, name="eye")
        pictures.append(shot.result.image)
    assert pictures[0].std() > 10  # something is drawn
    assert np.array_equal(pictures[0], pictures[1])
    # the naive way would not be exact: absolute float64 positions lose the offset
    absolute = np.array(far_origin.to_floats()) + np.array(offset.to_floats())
    assert not np.array_equal(absolute - np.array(far_origin.to_floats()), np.array(offset.to_floats()))
