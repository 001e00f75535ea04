"""USD PointInstancer export: still uses of one Prototype side by side become one instancer (spec 9.1),
read back by the USD importer into one Prototype and the same Instances."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.api import read_scene, write_scene
from hwtool.binary.reader import from_bytes
from hwtool.binary.writer import to_bytes
from hwtool.diagnostics import Diagnostics
from hwtool.exporters import usd
from hwtool.exporters.gpu_instancing import fold_gpu_instances
from hwtool.exporters.scenetree import export_tree
from hwtool.model import Geom, Group, Instance, Prototype, children_of

from importers.scene_helpers import walk

from . import reference, scenes

pxr = pytest.importorskip("pxr")


@pytest.fixture(scope="module", params=[".usda", ".usdc"])
def forest_usd(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("pi") / f"forest{request.param}"
    stats = usd.write(scenes.forest(), path, None, Diagnostics(echo=False))
    return path, stats


def _open(path):
    from pxr import Usd
    stage = Usd.Stage.Open(str(path))
    assert stage is not None
    return stage


def _instancers(stage) -> dict[str, object]:
    from pxr import UsdGeom
    return {str(p.GetPath()): UsdGeom.PointInstancer(p) for p in stage.Traverse()
            if p.GetTypeName() == "PointInstancer"}


def test_which_uses_become_point_instancers(forest_usd):
    path, stats = forest_usd
    stage = _open(path)
    pis = _instancers(stage)
    # the animated grove is its instancer; the park (own mesh) gets one named like the mesh; the
    # named oaks fold too (names kept); the single and the swaying uses stay instanceable references
    counts = {k: len(v.GetProtoIndicesAttr().Get()) for k, v in pis.items()}
    assert counts == {"/forest/grove": 6, "/forest/park/tree": 3, "/forest/named": 2}
    assert stats["point_instancers"] == 3 and stats["point_instances"] == 11
    for key, pi in pis.items():
        targets = pi.GetPrototypesRel().GetTargets()
        assert [str(t) for t in targets] == [f"{key}/Prototypes/tree"]
        proto = stage.GetPrimAtPath(targets[0])
        assert proto.IsInstance() and proto.GetPrototype() == stage.GetPrimAtPath("/forest/single/tree") \
            .GetPrototype()
        assert set(pi.GetProtoIndicesAttr().Get()) == {0}
    names = stage.GetPrimAtPath("/forest/named").GetCustomDataByKey("holoweb:instanceNames")
    assert list(names) == ["oak_a", "oak_b"]
    assert stage.GetPrimAtPath("/forest/grove").GetCustomDataByKey("holoweb:instanceNames") is None
    # the tree's box is written once, the fountain once
    assert stats["meshes"] == 2
    # a use that draws nothing else is the instanceable reference itself (its name, its transform)
    assert stage.GetPrimAtPath("/forest/swaying/swaying_0/tree").IsInstance()
    assert stage.GetPrimAtPath("/forest/single/tree").GetAttribute("xformOp:scale").Get()[0] != 1.0


def test_validators_report_no_errors(forest_usd):
    path, _ = forest_usd
    try:
        from pxr import UsdValidation
    except ImportError:
        from pxr import UsdUtils
        checker = UsdUtils.ComplianceChecker(rootPackageOnly=False, skipVariants=False)
        checker.CheckCompliance(str(path))
        assert checker.GetErrors() == [] and checker.GetFailedChecks() == []
        return
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    errors = [e for e in context.Validate(_open(path)) if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert [e.GetMessage() for e in errors] == []


def _usd_drawn(stage, code) -> dict[str, list[np.ndarray]]:
    """mesh prim name -> world points of each drawing, by usd-core's own xform and instancer rules."""
    from pxr import Usd, UsdGeom
    cache = UsdGeom.XformCache(code)
    out: dict[str, list[np.ndarray]] = {}
    instancers = _instancers(stage)

    def rows(m):
        return np.array(m, dtype=np.float64).reshape(4, 4)

    def world(points, m):
        return points @ m[:3, :3] + m[3, :3]

    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies()):
        if prim.GetTypeName() != "Mesh" or any(prim.GetPath().HasPrefix(k) for k in instancers):
            continue
        if UsdGeom.Imageable(prim).ComputeVisibility(code) == UsdGeom.Tokens.invisible:
            continue
        points = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(code), dtype=np.float64)
        out.setdefault(prim.GetName(), []).append(world(points, rows(cache.GetLocalToWorldTransform(prim))))
    for key, pi in instancers.items():
        base = rows(cache.GetLocalToWorldTransform(pi.GetPrim()))
        protos = [stage.GetPrimAtPath(t) for t in pi.GetPrototypesRel().GetTargets()]
        indices = pi.GetProtoIndicesAttr().Get(code)
        for index, m in zip(indices, pi.ComputeInstanceTransformsAtTime(code, code)):
            for prim in Usd.PrimRange(protos[index], Usd.TraverseInstanceProxies()):
                if prim.GetTypeName() != "Mesh":
                    continue
                rel, _ = cache.ComputeRelativeTransform(prim, protos[index])
                points = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(code), dtype=np.float64)
                out.setdefault(prim.GetName(), []).append(world(points, rows(rel) @ rows(m) @ base))
    return out


def test_world_positions_match_the_model(forest_usd):
    path, _ = forest_usd
    stage = _open(path)
    scene = scenes.forest()
    for t in (0.0, 0.55, 1.3, 1.95):
        ref = reference.drawn_geoms(scene, t)
        drawn = _usd_drawn(stage, t * usd.TIME_CODES_PER_SECOND)
        assert {k: len(v) for k, v in drawn.items()} == {k: len(v) for k, v in ref.items()}
        for name, uses in drawn.items():
            for points in uses:
                # float32 positions, quatf orientations: well inside a thousandth of a centimetre
                assert min(np.abs(c - points).max() for c in ref[name]) < 1e-3, (name, t)


def _tree(scene):
    """(Instances, Prototypes, Geoms, group names) of a scene."""
    found: dict[type, list] = {Instance: [], Prototype: [], Geom: [], Group: []}
    stack = list(scene.roots)
    while stack:
        node = stack.pop()
        for kind in found:
            if type(node) is kind:
                found[kind].append(node)
        stack.extend(children_of(node))
    return found


def test_hwb_usda_hwb_round_trip(tmp_path):
    """.hwb -> usda -> .hwb: the same Instances of one Prototype, no geometry twice, the same world
    positions, the named uses' names."""
    original = from_bytes(to_bytes(scenes.forest()))
    path = tmp_path / "forest.usda"
    write_scene(original, path, None, Diagnostics(echo=False))
    back = read_scene(path, None, Diagnostics(echo=False))
    a, b = _tree(original), _tree(back)
    assert len(b[Instance]) == len(a[Instance]) == 14
    assert len(b[Prototype]) == 1 and all(i.prototype is b[Prototype][0] for i in b[Instance])
    assert sorted(g.name for g in b[Geom]) == sorted(g.name for g in a[Geom]) == ["fountain", "trunk"]
    # each use is one Instance again, named as it was (anonymous ones of an instancer: <node>#<k>)
    assert {"oak_a", "oak_b"} | {f"grove#{k}" for k in range(6)} <= {i.name for i in b[Instance]}
    assert b[Prototype][0].name == "tree"
    diagonal = None
    for t in (0.0, 0.55, 1.3):
        ref, got = reference.drawn_geoms(original, t), reference.drawn_geoms(back, t)
        assert {k: len(v) for k, v in got.items()} == {k: len(v) for k, v in ref.items()}
        if diagonal is None:
            every = np.concatenate([p for uses in ref.values() for p in uses])
            diagonal = float(np.linalg.norm(np.ptp(every, axis=0)))
        for name, uses in got.items():
            for points in uses:   # re-encoded streams order their vertices anew: nearest points
                assert min(_hausdorff(c, points) for c in ref[name]) < 1e-3 * diagonal, (name, t)


def _hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    from scipy.spatial import cKDTree
    return max(float(cKDTree(a).query(b)[0].max()), float(cKDTree(b).query(a)[0].max()))


def test_usd_hwb_usd_gives_the_same_instancers(tmp_path):
    """usda -> .hwb -> usda: the same instancers, counts and names (the round trip is stable)."""
    first, again = tmp_path / "first.usda", tmp_path / "again.usda"
    usd.write(scenes.forest(), first, None, Diagnostics(echo=False))
    scene = read_scene(first, None, Diagnostics(echo=False))
    stats = usd.write(from_bytes(to_bytes(scene)), again, None, Diagnostics(echo=False))
    assert stats["point_instances"] == 11

    def summary(path):
        stage = _open(path)
        out = {}
        for key, pi in _instancers(stage).items():
            names = pi.GetPrim().GetCustomDataByKey("holoweb:instanceNames")
            out[key.rsplit("/", 1)[-1]] = (len(pi.GetProtoIndicesAttr().Get()), list(names or []))
        return out

    assert summary(again) == summary(first) == {"grove": (6, []), "tree": (3, []),
                                                 "named": (2, ["oak_a", "oak_b"])}


def test_named_uses_fold_only_where_names_are_kept():
    """The shared fold (glTF's EXT_mesh_gpu_instancing rules): named uses stay nodes unless named=True."""
    diag = Diagnostics(echo=False)
    plain, named = export_tree(scenes.forest(), diag), export_tree(scenes.forest(), diag)
    assert fold_gpu_instances(plain) == 9 and fold_gpu_instances(named, named=True) == 11
    oaks = next(n for n in named.roots if n.name == "named")
    assert len(oaks.instances) == 2 and oaks.instance_names == ["oak_a", "oak_b"] and not oaks.children
    grove = next(n for n in plain.roots if n.name == "grove")
    assert grove.instance_names == [""] * 6
    assert [c.name for c in next(n for n in plain.roots if n.name == "named").children] == ["oak_a", "oak_b"]


def test_a_node_with_a_light_keeps_its_xform_and_gets_an_instancer_child(tmp_path):
    """A node that draws instances and also carries a light: an Xform with the light and a
    PointInstancer child named like the mesh; the importer brings back both."""
    from hwtool.model import GenOri, HRoot, Light, LightType, Scene

    bp, bt, bn = scenes.box(2.0)
    proto = Prototype(name="post", children=[scenes.geom(bp, bt, normals=bn, name="pole")])
    lamps = Group(name="lamps", transform=GenOri(translation=(0.0, 50.0, 0.0)), children=[
        Light(name="glow", light_type=LightType.LOCAL),
        *[Instance(name="post", prototype=proto, transform=GenOri(translation=(10.0 * k + 10.0, 0.0, 0.0)))
          for k in range(4)]])
    scene = Scene([HRoot(name="street", children=[proto, lamps])])
    path = tmp_path / "street.usda"
    stats = usd.write(scene, path, None, Diagnostics(echo=False))
    stage = _open(path)
    assert stage.GetPrimAtPath("/street/lamps").GetTypeName() == "Xform"
    assert stage.GetPrimAtPath("/street/lamps/post").GetTypeName() == "PointInstancer"
    assert stage.GetPrimAtPath("/street/lamps/glow").GetTypeName() == "SphereLight"
    assert stats["point_instances"] == 4
    back = read_scene(path, None, Diagnostics(echo=False))
    found = _tree(back)
    assert len(found[Instance]) == 4 and len(found[Prototype]) == 1
    lights = [n for n in walk(back) if isinstance(n, Light)]
    assert [n.name for n in lights] == ["glow"]
    for t in (0.0,):
        ref, got = reference.drawn_geoms(scene, t), reference.drawn_geoms(back, t)
        assert len(got["pole"]) == 4
        for points in got["pole"]:
            assert min(_hausdorff(c, points) for c in ref["pole"]) < 1e-3



def test_instances_beyond_float_range_stay_xforms(tmp_path):
    """PointInstancer positions are float: uses placed past its range keep double-precision Xforms."""
    import warnings

    from hwtool.model import GenOri, HRoot, Scene

    bp, bt, bn = scenes.box(2.0)
    proto = Prototype(name="post", children=[scenes.geom(bp, bt, normals=bn, name="pole")])
    far = Group(name="far", children=[Instance(name="post", prototype=proto,
                                               transform=GenOri(translation=(1e39 * (k + 1), 0.0, 0.0)))
                                      for k in range(3)])
    path = tmp_path / "far.usda"
    with warnings.catch_warnings():
        warnings.simplefilter("error")     # no numpy overflow warning either
        stats = usd.write(Scene([HRoot(name="street", children=[proto, far])]), path, None,
                          Diagnostics(echo=False))
    assert stats["point_instancers"] == 0 and stats["point_instances"] == 0
    stage = _open(path)
    assert not _instancers(stage)
    placed = [stage.GetPrimAtPath(f"/street/far/post_{k}") for k in range(3)]
    assert [p.GetAttribute("xformOp:translate").Get()[0] for p in placed] == [1e39, 2e39, 3e39]
    assert all(stage.GetPrimAtPath(f"/street/far/post_{k}/post").IsInstance() for k in range(3))
