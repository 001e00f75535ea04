"""A Prototype of several Geoms through USD and back (spec 9.1): .hwb -> USD -> .hwb keeps one
Prototype holding those Geoms and one Instance per use, for instanceable references and for
PointInstancers alike; USD -> .hwb -> USD writes the same prims again."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.api import read_scene, write_scene
from hwtool.binary.reader import from_bytes
from hwtool.binary.writer import to_bytes
from hwtool.diagnostics import Diagnostics
from hwtool.exporters import usd
from hwtool.model import Flags, GenOri, Group, HRoot, Instance, PPath, Prototype, Scene, children_of

from importers.scene_helpers import kinds
from importers.test_usd_prototype_import import assert_same_drawings, hw_drawn, usd_drawn

from . import reference, scenes

pxr = pytest.importorskip("pxr")


def orchard() -> Scene:
    """One Prototype of two Geoms used: at a node's own frame, by a named use, by a row of still
    uses (a PointInstancer), by two named still uses (a PointInstancer with names) and by an
    animated use (an instanceable reference with time samples)."""
    bp, bt, bn = scenes.box(4.0)
    sp, st, sn = scenes.sphere(3.0, 6, 8)
    proto = Prototype(name="tree", children=[
        scenes.geom(bp + (0, 2, 0), bt, normals=bn, name="trunk", color=(0.4, 0.3, 0.1)),
        scenes.geom(sp + (0, 7, 0), st, normals=sn, name="crown", color=(0.1, 0.6, 0.2))])

    def use(name, **g):
        return Instance(name=name, prototype=proto, transform=GenOri.from_axis_angle(**g) if g else GenOri())

    walk = PPath(name="walk", forward_time=2.0, points=((0.0, 0.0, 0.0, 0.0), (1.0, 40.0, 0.0, 0.0)))
    return Scene([HRoot(name="orchard", children=[
        proto,
        Group(name="lone", transform=GenOri(translation=(0.0, 50.0, 0.0)), children=[use("tree")]),
        Group(name="gate", transform=GenOri(translation=(0.0, -50.0, 0.0)), children=[
            use("oak", axis=(0, 1, 0), angle=0.4, translation=(1.0, 2.0, 3.0), scale=1.5)]),
        Group(name="row", children=[use("tree", axis=(0, 1, 0), angle=0.3 * k, translation=(20.0 * k + 20, 0.0, 0.0))
                                    for k in range(3)]),
        Group(name="named", transform=GenOri(translation=(-80.0, 0.0, 0.0)), children=[
            use("elm_a", axis=(1, 0, 0), angle=0.2, translation=(10.0, 0.0, 0.0)),
            use("elm_b", axis=(0, 0, 1), angle=-0.5, translation=(-10.0, 0.0, 0.0), scale=0.5)]),
        Group(name="walker", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM,
              transform=GenOri(translation=(0.0, 0.0, 80.0)), children=[walk, use("tree")])])])



def geom_worlds(scene, t: float) -> dict[str, list[np.ndarray]]:
    """Geom name -> the world 4x4 of each drawing of it at time t (its denormalizing transform
    included), by the model's semantics (`reference.drawings`)."""
    out: dict = {}
    for geom, m in reference.drawings(scene, t):
        out.setdefault(geom.name, []).append(m @ geom.transform.to_matrix())
    return out


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_hwb_usd_hwb_keeps_one_prototype_of_two_geoms(tmp_path, suffix):
    from pxr import Usd

    original = from_bytes(to_bytes(orchard()))
    path = tmp_path / f"orchard{suffix}"
    stats = usd.write(original, path, None, Diagnostics(echo=False))
    assert stats["meshes"] == 2 and stats["point_instancers"] == 2 and stats["point_instances"] == 5
    stage = Usd.Stage.Open(str(path))
    assert_same_drawings(usd_drawn(stage, 0), hw_drawn(original), 1e-3)   # USD draws what the model does
    back = read_scene(path, None, Diagnostics(echo=False))
    protos, instances = kinds(back, "Prototype"), kinds(back, "Instance")
    assert [p.name for p in protos] == ["tree"]
    assert [g.name for g in children_of(protos[0])] == ["trunk", "crown"]
    assert len(kinds(back, "Geom")) == 2                              # no mesh encoded twice
    assert len(instances) == len(kinds(original, "Instance")) == 8
    assert all(i.prototype is protos[0] for i in instances)
    assert {"oak", "elm_a", "elm_b"} <= {i.name for i in instances}
    for t in (0.0, 0.7, 1.6):
        want, got = geom_worlds(original, t), geom_worlds(back, t)
        assert {k: len(v) for k, v in got.items()} == {k: len(v) for k, v in want.items()}
        for name, worlds in got.items():
            for w in worlds:   # re-encoded from decoded positions: the same frame within a quantum
                scale = np.cbrt(abs(np.linalg.det(w[:3, :3])))
                assert min(np.abs(w - v).max() for v in want[name]) < 1e-4 * max(scale, 1.0), (name, t)
        ref, drawn = reference.drawn_geoms(original, t), reference.drawn_geoms(back, t)
        assert {k: len(v) for k, v in drawn.items()} == {k: len(v) for k, v in ref.items()}


def test_usd_hwb_usd_writes_the_same_prims(tmp_path):
    """The round trip is stable: the shared class prim holds both meshes, the same instancers with
    the same names and the same instanceable references."""
    from pxr import Usd

    first, again = tmp_path / "first.usda", tmp_path / "again.usda"
    usd.write(orchard(), first, None, Diagnostics(echo=False))
    scene = read_scene(first, None, Diagnostics(echo=False))
    write_scene(from_bytes(to_bytes(scene)), again, None, Diagnostics(echo=False))

    def summary(path):
        stage = Usd.Stage.Open(str(path))
        meshes = sorted(str(p.GetPath()).rsplit("/", 2)[-2] + "/" + p.GetName() for p in stage.Traverse(
            Usd.PrimAllPrimsPredicate) if p.GetTypeName() == "Mesh")
        instancers = sorted((p.GetName(), len(p.GetAttribute("protoIndices").Get()),
                             tuple(p.GetCustomDataByKey("holoweb:instanceNames") or ()))
                            for p in stage.Traverse() if p.GetTypeName() == "PointInstancer")
        instanceable = sum(1 for p in stage.Traverse() if p.IsInstance())
        return meshes, instancers, instanceable

    assert summary(again) == summary(first)
    meshes, instancers, instanceable = summary(first)
    assert meshes == ["tree/crown", "tree/trunk"]
    assert instancers == [("named", 2, ("elm_a", "elm_b")), ("row", 3, ())]
    assert instanceable == 5      # lone/tree, gate/oak, walker/tree and each instancer's prototype
