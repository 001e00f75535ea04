"""Validation (spec 3-10): one minimal scene per rule, the valid world, deep and cyclic graphs."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

import hwtool.model as M
from hwtool.diagnostics import Severity
from hwtool.model import Flags, GenOri
from hwtool.model.issues import ISSUES
from hwtool.model.validate import validate

from .worlds import ANI_X, find, one_root, valid_world

DOCS = Path(__file__).resolve().parents[2] / "docs" / "object-model.md"


def codes(scene) -> set[str]:
    return {i.code for i in validate(scene)}


def spin(**kw):
    return M.RPath(points=[(0, 0, 0, 0, 1), (1, 0, 0, 0, 1)], **kw)


def world_with(name: str, change):
    scene = valid_world()
    change(find(scene, name), scene)
    return scene


def _shared():
    g = M.Geom()
    return one_root(M.Group(children=[g]), M.Group(children=[g]))


def _cycle():
    a = M.Group(name="a")
    b = M.Group(name="b", children=[a])
    a.children.append(b)
    return one_root(a)


def _proto_cycle():
    p = M.Prototype(name="P")
    q = M.Prototype(name="Q", children=[M.Instance(flags=Flags.INSTANCE, prototype=p)])
    p.children.append(M.Instance(flags=Flags.INSTANCE, prototype=q))
    return one_root(p, q)


def _set(attr, value):
    def change(node, scene):
        setattr(node, attr, value)
    return change


CASES = {
    "HW-W-EMPTY-SCENE": lambda: M.Scene([]),
    "HW-E-ROOT-KIND": lambda: M.Scene([M.Group()]),
    "HW-E-HROOT-PARENT": lambda: one_root(M.HRoot()),
    "HW-E-NODE-CYCLE": _cycle,
    "HW-E-NODE-SHARED": _shared,
    "HW-E-NOT-A-NODE": lambda: world_with("move", lambda n, s: n.children.append("geometry")),
    "HW-W-DEPTH": lambda: _chain(30),
    "HW-E-COMPONENT": lambda: world_with("arm", _set("material_index", 999)),
    "HW-E-NONFINITE": lambda: one_root(M.Geom(opacity=float("nan"))),
    "HW-E-FLAG-UNKNOWN": lambda: one_root(M.Geom(flags=1 << 30)),
    "HW-E-FLAG-KIND": lambda: one_root(M.Geom(flags=Flags.CULL_SEP)),
    "HW-E-FLAG-TRANSFORM-CONFLICT": lambda: one_root(
        M.Geom(flags=Flags.CONSTANT_TRANSFORM | Flags.DYNAMIC_TRANSFORM)),
    "HW-E-FLAG-ANI-CONFLICT": lambda: one_root(M.Group(flags=ANI_X | Flags.ELE_ANI_ATTR, children=[spin()])),
    "HW-E-ELE-ANI-MISSING": lambda: one_root(M.Group(children=[spin()])),
    "HW-E-ELE-ANI-SPURIOUS": lambda: one_root(M.Group(flags=Flags.ELE_ANI_PRESENT, children=[M.Geom()])),
    "HW-E-ELE-ANI-XFORM": lambda: one_root(M.Group(flags=Flags.ELE_ANI_PRESENT, children=[spin()])),
    "HW-E-ELE-ANI-ATTR": lambda: one_root(M.Group(flags=Flags.ELE_ANI_PRESENT, children=[
        M.Opacator(points=[(0, 1), (1, 0)])])),
    "HW-E-CONSTANT-TRANSFORM-ANIMATED": lambda: one_root(
        M.Group(flags=ANI_X | Flags.CONSTANT_TRANSFORM, children=[spin()])),
    "HW-W-INSTANCE-FLAG": lambda: world_with("P", lambda p, s: s.roots[0].children.append(
        M.Instance(prototype=p, children=[M.Geom()]))),
    "HW-I-DB-ORG-CULL-SEP": lambda: one_root(M.Group(flags=Flags.DB_ORG)),
    "HW-I-DB-ORG-DEPTH": lambda: one_root(M.Group(children=[M.Group(flags=Flags.DB_ORG | Flags.CULL_SEP)])),
    "HW-I-UNKNOWN-KIND": lambda: one_root(_Future()),
    "HW-W-TEXCOORDS-MISSING": lambda: world_with("arm", lambda g, s: setattr(
        g, "geometry", M.CompressedGeometry(data=b"\x01\x02", data_present=M.DataPresent.NORMALS))),
    "HW-W-OPERATOR-NOT-FIRST": lambda: one_root(M.Group(children=[M.Geom(), spin()])),
    "HW-W-OPERATOR-HROOT": lambda: one_root(spin(), flags=ANI_X),
    "HW-W-EPS-NOT-FIRST": lambda: one_root(M.Group(children=[M.Geom(), M.EnvironmentProximitySphere()])),
    "HW-W-ASPECT-UNSCOPED": lambda: one_root(M.Fog()),
    "HW-E-QUAT-NORM": lambda: one_root(M.Geom(transform=GenOri(rotation=(0, 0, 0, 0.5)))),
    "HW-E-SCALE": lambda: one_root(M.Geom(transform=GenOri(scale=-1))),
    "HW-E-ALPHA-EMPTY": lambda: one_root(M.Group(flags=ANI_X, children=[M.PPath()])),
    "HW-E-ALPHA-START": lambda: one_root(M.Group(flags=ANI_X, children=[M.Scaler(points=[(0.1, 1), (1, 2)])])),
    "HW-E-ALPHA-END": lambda: one_root(M.Group(flags=ANI_X, children=[M.Scaler(points=[(0, 1), (0.9, 2)])])),
    "HW-E-ALPHA-ORDER": lambda: one_root(M.Group(flags=ANI_X, children=[
        M.Scaler(points=[(0, 1), (0.6, 2), (0.4, 2), (1, 1)])])),
    "HW-E-ANI-TIME": lambda: one_root(M.Group(flags=ANI_X, children=[spin(forward_time=-1)])),
    "HW-W-ANI-ZERO-PERIOD": lambda: one_root(M.Group(flags=ANI_X, children=[spin(forward_time=0)])),
    "HW-E-SCALER-VALUE": lambda: one_root(M.Group(flags=ANI_X, children=[M.Scaler(points=[(0, 1), (1, 0)])])),
    "HW-W-COLOR-RANGE": lambda: one_root(M.Geom(color=(2, 0, 0))),
    "HW-W-OPACITY-RANGE": lambda: one_root(M.Geom(opacity=1.5)),
    "HW-E-LOD-ORDER": lambda: world_with("lod", lambda g, s: setattr(g.children[0], "distances", (10.0, 100.0))),
    "HW-W-LOD-EQUAL": lambda: world_with("lod", lambda g, s: setattr(g.children[0], "distances", (10.0, 10.0))),
    "HW-E-LOD-NEGATIVE": lambda: world_with("lod", lambda g, s: setattr(g.children[0], "distances", (10.0, -1.0))),
    "HW-W-LOD-CHILDREN": lambda: world_with("lod", lambda g, s: setattr(g.children[0], "distances", (10.0,))),
    "HW-W-SWITCH-EMPTY": lambda: one_root(M.Group(flags=Flags.ELE_ANI_PRESENT, children=[M.TLoop()])),
    "HW-W-MOVIE-FRAMES": lambda: world_with("movie", lambda g, s: setattr(g.children[0], "frames", (b"BM..",))),
    "HW-E-MOVIE-FRAME-TIME": lambda: world_with("movie", lambda g, s: setattr(g.children[0], "frame_time", 0.0)),
    "HW-W-SOUND-AUDIO": lambda: world_with("sound", lambda g, s: setattr(g.children[0], "audio", b"")),
    "HW-W-SOUND-VOLUME": lambda: world_with("sound", lambda g, s: setattr(g.children[0], "volume", 2.0)),
    "HW-E-LIGHT-NUMBER": lambda: world_with("env", lambda g, s: setattr(g.children[1], "number", 8)),
    "HW-E-LIGHT-ANGLE": lambda: world_with("env", lambda g, s: setattr(g.children[1], "angle", 2.0)),
    "HW-E-LIGHT-ATTENUATION": lambda: world_with("env", lambda g, s: setattr(g.children[1], "attenuation2", -1.0)),
    "HW-W-LIGHT-EXPONENT": lambda: world_with("env", lambda g, s: setattr(g.children[1], "exponent", 200.0)),
    "HW-E-FOG-SCALE": lambda: world_with("env", lambda g, s: setattr(g.children[5], "front_scale", 1.5)),
    "HW-E-DISTANCE": lambda: world_with("env", lambda g, s: setattr(g.children[6], "front_distance", 0.0)),
    "HW-W-RANGE-ORDER": lambda: world_with("env", lambda g, s: setattr(g.children[5], "front_distance", 20000.0)),
    "HW-E-FADE-LEVEL": lambda: world_with("env", lambda g, s: setattr(g.children[7], "level", 2.0)),
    "HW-E-RAMP": lambda: world_with("env", lambda g, s: setattr(g.children[3], "ramp", ((0.5, 0, 0, 0),))),
    "HW-E-INDEX-ZERO": lambda: one_root(M.Material(index=0)),
    "HW-E-INDEX-DUPLICATE": lambda: one_root(M.Material(index=3), M.Material(index=3)),
    "HW-E-MATERIAL-UNRESOLVED": lambda: one_root(M.Group(children=[M.Geom(material_index=2)]), M.Material(index=3)),
    "HW-E-TEXTURE-UNRESOLVED": lambda: one_root(M.Geom(texture_index=4)),
    "HW-E-TEXTURE-SOURCE": lambda: one_root(M.Texture(index=1)),
    "HW-W-TEXTURE-IMAGE": lambda: one_root(M.Texture(index=1, image=b"GIF89a")),
    "HW-E-TEXTURE-SCALE": lambda: one_root(M.Texture(index=1, uri="t.png", scale_t=0.0)),
    "HW-W-SHININESS": lambda: one_root(M.Material(shininess=300)),
    "HW-E-RADIUS": lambda: one_root(M.ProximitySphere(radius=0)),
    "HW-E-LINK-URI": lambda: one_root(M.Link()),
    "HW-W-LINK-EXTERNAL": lambda: one_root(M.Link(uri="../../etc/world.hwb")),
    "HW-W-JAVA-CODE": lambda: one_root(M.Java(routine="x")),
    "HW-W-JAVA-BYTECODE": lambda: one_root(M.Java(routine="x", bytecode=b"\x00\x01")),
    "HW-E-REF-UNRESOLVED": lambda: one_root(M.Java(routine="x", source="s", arguments=[M.Geom()])),
    "HW-E-REF-READ-DISABLED": lambda: _read_disabled(),
    "HW-E-INSTANCE-PROTOTYPE": lambda: one_root(M.Instance(flags=Flags.INSTANCE)),
    "HW-E-INSTANCE-ARGUMENTS": lambda: world_with("P", lambda p, s: s.roots[0].children.append(
        M.Instance(flags=Flags.INSTANCE, prototype=p, children=[M.Text()]))),
    "HW-E-INSTANCE-NESTED-PROTOTYPE": lambda: world_with("P", lambda p, s: s.roots[0].children.append(
        M.Instance(flags=Flags.INSTANCE, prototype=p, children=[M.Prototype()]))),
    "HW-E-INSTANCE-RECURSIVE": _proto_cycle,
    "HW-E-PROTOTYPE-PARAMETER": lambda: world_with("P", lambda p, s: p.parameters.append(find(s, "arm"))),
}


@dataclasses.dataclass(eq=False)
class _Future(M.Node):
    """A record kind from a later hwtool (no KIND here), as a reader keeps it."""

    kind_id: int = 999


def _chain(depth: int):
    node = M.Group()
    for _ in range(depth):
        node = M.Group(children=[node])
    return one_root(node)


def _read_disabled():
    hidden = M.Geom(name="hidden")
    return one_root(M.Group(flags=Flags.READ_DISABLED, children=[hidden]),
                    M.Java(routine="x", source="s", arguments=[hidden]))


def test_the_valid_world_has_no_issues():
    assert validate(valid_world()) == []


@pytest.mark.parametrize("code", sorted(CASES))
def test_each_rule_fires(code):
    issues = validate(CASES[code](), max_depth=20)
    found = [i for i in issues if i.code == code]
    assert found, f"{code} not reported; got {[i.code for i in issues]}"
    assert all(i.severity is ISSUES[code][0] for i in found)


def test_every_issue_code_has_a_case_and_a_doc_line():
    assert set(CASES) == set(ISSUES)
    documented = set(re.findall(r"^\| `(HW-[EWI]-[A-Z0-9-]+)`", DOCS.read_text(encoding="utf-8"), re.M))
    assert documented == set(ISSUES)


def test_issue_paths_name_nodes_from_the_root():
    scene = one_root(M.Group(name="Arm", children=[M.Geom(opacity=3)]), M.Group(name="Arm"),
                     M.Group(name="Arm", children=[M.Geom(name="g", color=(5, 5, 5))]))
    wheres = sorted(i.where for i in validate(scene))
    assert wheres == ["node /Root/Arm[0]/Geom", "node /Root/Arm[2]/g"]


def test_severities_are_stable_per_code():
    assert all(code[3] == {"error": "E", "warning": "W", "info": "I"}[sev.value] for code, (sev, _) in ISSUES.items())


def test_deep_chain_and_deep_cycle_do_not_recurse():
    node = bottom = M.Group(name="bottom")
    for _ in range(100_000):
        node = M.Group(children=[node])
    root = M.HRoot(name="Root", children=[node])
    assert [i.code for i in validate(M.Scene([root]))] == ["HW-W-DEPTH"]
    bottom.children.append(root)
    issues = validate(M.Scene([root]))
    cycle = [i for i in issues if i.code == "HW-E-NODE-CYCLE"]
    assert len(cycle) == 1 and "more..." in cycle[0].where and len(cycle[0].where) < 1000


def test_validation_does_not_change_the_scene():
    scene = valid_world()
    before = repr([(type(n).__name__, n.name) for n in scene.roots[0].children])
    validate(scene)
    assert repr([(type(n).__name__, n.name) for n in scene.roots[0].children]) == before


def test_materials_resolve_in_enclosing_groups_only():
    inner = M.Group(children=[M.Material(index=2), M.Geom(name="uses2", material_index=2)])
    scene = one_root(inner, M.Geom(name="outside", material_index=2))
    bad = [i.where for i in validate(scene) if i.code == "HW-E-MATERIAL-UNRESOLVED"]
    assert bad == ["node /Root/outside"]


def test_errors_count_as_severity_error():
    issues = validate(one_root(M.Material(index=0), M.Geom(color=(3, 0, 0))))
    assert {i.severity for i in issues} == {Severity.ERROR, Severity.WARNING}
