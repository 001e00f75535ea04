"""USD exporter: the stage opens in usd-core, passes the compliance checker, and holds the scene."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.exporters import usd

from . import reference, scenes

pxr = pytest.importorskip("pxr")


@pytest.fixture(scope="module", params=[".usda", ".usdc", ".usdz"])
def stage_path(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("usd") / f"showcase{request.param}"
    stats = usd.write(scenes.showcase(), path, None, Diagnostics(echo=False))
    return path, stats


def _open(path):
    from pxr import Usd
    stage = Usd.Stage.Open(str(path))
    assert stage is not None
    return stage


def test_stage_metadata_and_counts(stage_path):
    from pxr import UsdGeom
    path, stats = stage_path
    stage = _open(path)
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert stage.GetDefaultPrim().GetName() == "showcase"
    kinds = {}
    for prim in stage.Traverse():
        kinds[prim.GetTypeName()] = kinds.get(prim.GetTypeName(), 0) + 1
    # composed: ball, quad, detail (finest LOD selected), frame0, frame1, glowball (the box is in
    # the prototype class); written: those, the coarse LOD variant and the box
    assert kinds["Mesh"] == 6 and stats["meshes"] == 8
    assert kinds["DistantLight"] == 1 and kinds["SphereLight"] == 1 and kinds["DomeLight"] == 1
    assert kinds["Camera"] == 1
    assert stats["lod_variant_sets"] == 1


def test_validators_report_no_errors(stage_path):
    """usd-core's validators (UsdValidation; the ComplianceChecker on older usd-core)."""
    path, _ = stage_path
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
    errors = [e for e in context.Validate(_open(path))
              if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert [e.GetMessage() for e in errors] == []


def test_animated_xforms_match_the_model(stage_path):
    """World positions of every drawn Geom at several times, from USD's own xform evaluation."""
    from pxr import UsdGeom
    path, _ = stage_path
    stage = _open(path)
    scene = scenes.showcase()
    cache_times = np.linspace(0.0, 3.0, 13)
    for t in cache_times:
        code = t * usd.TIME_CODES_PER_SECOND
        cache = UsdGeom.XformCache(code)
        ref = reference.drawn_geoms(scene, t)
        for prim in stage.Traverse():
            if prim.GetTypeName() != "Mesh" or prim.GetPath().HasPrefix("/showcase/Prototypes"):
                continue
            if UsdGeom.Imageable(prim).ComputeVisibility(code) == UsdGeom.Tokens.invisible:
                continue
            points = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(code), dtype=np.float64)
            m = np.array(cache.GetLocalToWorldTransform(prim), dtype=np.float64).T
            world = points @ m[:3, :3].T + m[:3, 3]
            name = prim.GetName().replace("_", ".") if prim.GetName().startswith("detail") else prim.GetName()
            best = min(np.abs(c - world).max() for c in ref[name])
            assert best < 1e-3, (t, prim.GetPath(), best)


def test_instances_reference_one_prototype(stage_path):
    path, _ = stage_path
    stage = _open(path)
    instances = [p for p in stage.Traverse() if p.IsInstance()]
    assert len(instances) == 2
    assert len({p.GetPrototype().GetPath() for p in instances}) == 1


def test_lod_variants(stage_path):
    path, _ = stage_path
    stage = _open(path)
    detail = stage.GetPrimAtPath("/showcase/detail")
    vset = detail.GetVariantSets().GetVariantSet("LOD")
    assert vset.GetVariantNames() == ["LOD0", "LOD1"]
    assert vset.GetVariantSelection() == "LOD0"
    assert list(detail.GetCustomDataByKey("holoweb:lodDistances")) == [5000.0, 800.0, 0.0]


def test_usda_is_deterministic(tmp_path):
    a, b = tmp_path / "a.usda", tmp_path / "b.usda"
    usd.write(scenes.showcase(), a, None, Diagnostics(echo=False))
    usd.write(scenes.showcase(), b, None, Diagnostics(echo=False))
    assert a.read_text().replace("a_0.png", "X") == b.read_text().replace("b_0.png", "X")


def test_usdz_is_one_deterministic_package(tmp_path):
    """A .usdz holds the layer (first, as USD requires) and its texture images, nothing is
    written beside it, and it carries no time of writing (usd-core's zip writer stamps one)."""
    import zipfile
    out = tmp_path / "out" / "showcase.usdz"
    out.parent.mkdir()
    usd.write(scenes.showcase(), out, None, Diagnostics(echo=False))
    assert sorted(p.name for p in out.parent.iterdir()) == ["showcase.usdz"]
    with zipfile.ZipFile(out) as package:
        entries = package.infolist()
        assert package.testzip() is None
    assert entries[0].filename == "showcase.usdc" and any(e.filename.endswith(".png") for e in entries[1:])
    assert {e.date_time for e in entries} == {(1980, 1, 1, 0, 0, 0)}


def test_hwtool_reads_its_usd_back(tmp_path):
    """USD out -> USD in: meshes, transform operators, the LOD, lights and the camera come back."""
    from hwtool.api import read_scene
    from hwtool.model import LOD, Light, PPath, PRPath, RPath, Scaler, TeleportTarget, children_of

    path = tmp_path / "showcase.usda"
    usd.write(scenes.showcase(), path, None, Diagnostics(echo=False))
    scene = read_scene(path, None, Diagnostics(echo=False))
    kinds: dict[str, list[str]] = {}
    stack = list(scene.roots)
    while stack:
        node = stack.pop()
        kinds.setdefault(type(node).__name__, []).append(node.name)
        stack.extend(children_of(node))
    assert any(k in kinds for k in (RPath.__name__, PRPath.__name__))
    assert PRPath.__name__ in kinds or PPath.__name__ in kinds
    assert Scaler.__name__ in kinds and LOD.__name__ in kinds
    assert sorted(kinds[Light.__name__]) == ["fill", "spot", "sun"]
    assert kinds[TeleportTarget.__name__] == ["camera"]


def test_color_animation_as_display_color_samples(stage_path):
    from pxr import UsdGeom
    from hwtool.model import animation as anim

    path, _ = stage_path
    stage = _open(path)
    mesh = UsdGeom.Mesh(next(p for p in stage.Traverse() if p.GetName() == "glowball"))
    root = scenes.showcase().roots[0]
    group = next(c for c in root.children if c.name == "glow")
    colorer, opacator = group.children[0], group.children[1].children[0]
    for t in (0.0, 0.4, 1.5, 2.2, 3.0):
        code = t * usd.TIME_CODES_PER_SECOND
        rgb = mesh.GetDisplayColorPrimvar().Get(code)[0]
        a = mesh.GetDisplayOpacityPrimvar().Get(code)[0]
        assert list(rgb) == pytest.approx(anim.value_at(colorer, anim.alpha(colorer, t)), abs=1e-5)
        assert a == pytest.approx(anim.value_at(opacator, anim.alpha(opacator, t)), abs=1e-5)
