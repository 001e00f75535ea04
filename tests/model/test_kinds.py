"""Every object kind: registry, component tables in spec order, construction and coercion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwtool.errors import ValidationError
import hwtool.model as M
from hwtool.model import CType, Flags, GenOri, fields_of

# KIND -> KIND_ID: the .hwb record kinds; these numbers may never change.
STABLE_IDS = {
    "HRoot": 1, "Group": 2, "Prototype": 3, "Instance": 4, "Geom": 5, "Text": 6,
    "PPath": 16, "RPath": 17, "PRPath": 18, "Scaler": 19, "Colorer": 20, "Opacator": 21,
    "TLoop": 22, "Movie": 23, "Sound": 24, "LOD": 25, "AvatarSoul": 32, "TeleportTarget": 33,
    "Light": 48, "Sky": 49, "BackgroundRamp": 50, "BackgroundTexture": 51, "Fog": 52, "Clip": 53,
    "Fade": 54, "EnvironmentProximitySphere": 64, "ProximitySphere": 65, "Link": 66, "Java": 67,
    "Texture": 80, "Material": 81, "Collision": 82,
}

TIMING = [("time_zero", "f64"), ("phase", "f64"), ("forward_time", "f64"), ("backward_time", "f64"),
          ("forward_wait", "f64"), ("backward_wait", "f64"), ("waveform", "enum")]
BASE = [("flags", "flags"), ("name", "str"), ("transform", "gen_ori")]

# Spec tables 6-1 ... 10-1 (plus hwtool's documented decisions), in order.
TABLES = {
    "HRoot": [("flags", "flags"), ("name", "str"), ("position", "ucoord"), ("children", "children")],
    "Group": BASE + [("children", "children")],
    "Geom": BASE + [("color", "color3f"), ("opacity", "f32"), ("material_index", "u8"),
                    ("texture_index", "u8"), ("geometry", "geometry")],
    "PPath": BASE + TIMING + [("points", "records")],
    "RPath": BASE + TIMING + [("points", "records")],
    "TLoop": BASE + TIMING,
    "Movie": BASE + TIMING + [("frame_time", "f32"), ("frames", "bytes_list")],
    "Sound": BASE + TIMING + [("sample_time", "f32"), ("sound_type", "enum"), ("attenuation_factor", "f32"),
                              ("attenuation_distance", "f32"), ("volume", "f32"), ("audio", "bytes")],
    "LOD": BASE + TIMING + [("distances", "f64_list")],
    "AvatarSoul": BASE + [("center", "enum")],
    "TeleportTarget": BASE + [("center", "enum")],
    "Light": BASE + [("light_type", "enum"), ("angle", "f64"), ("attenuation1", "f64"), ("attenuation2", "f64"),
                     ("exponent", "f64"), ("number", "u8"), ("color", "color3f"), ("enabled", "bool")],
    "Fog": BASE + [("front_policy", "enum"), ("front_world", "enum"), ("front_distance", "f64"),
                   ("front_scale", "f32"), ("rear_policy", "enum"), ("rear_world", "enum"),
                   ("rear_scale", "f32"), ("rear_distance", "f64")],
    "Clip": BASE + [("front_policy", "enum"), ("front_world", "enum"), ("front_distance", "f64"),
                    ("rear_policy", "enum"), ("rear_world", "enum"), ("rear_distance", "f64")],
    "Java": BASE + [("routine", "str"), ("source", "str"), ("bytecode", "bytes"), ("arguments", "refs")],
    "Link": BASE + [("uri", "str"), ("load_policy", "enum"), ("unload_policy", "enum"), ("radius", "f64")],
}
LAYOUTS = {"PPath": "dddd", "RPath": "dffff", "PRPath": "ddddffff", "Scaler": "dd", "Colorer": "dfff",
           "Opacator": "df"}


def test_registry_is_complete_and_stable():
    assert {k.KIND: k.KIND_ID for k in M.ALL_KINDS} == STABLE_IDS
    for name in STABLE_IDS:
        cls = getattr(M, name)
        assert M.KINDS_BY_NAME[name] is cls and M.KINDS_BY_ID[STABLE_IDS[name]] is cls


@pytest.mark.parametrize("kind", sorted(TABLES))
def test_component_tables_in_spec_order(kind):
    cls = M.KINDS_BY_NAME[kind]
    assert [(n, c.ctype.value) for n, c in fields_of(cls)] == TABLES[kind]


@pytest.mark.parametrize("kind,layout", sorted(LAYOUTS.items()))
def test_control_array_layouts(kind, layout):
    comps = dict(fields_of(M.KINDS_BY_NAME[kind]))
    assert comps["points"].ctype is CType.RECORDS and comps["points"].layout == layout


@pytest.mark.parametrize("cls", M.ALL_KINDS, ids=lambda c: c.KIND)
def test_every_kind_builds_with_defaults_and_declares_everything(cls):
    node = cls()
    import dataclasses
    declared = {n for n, _ in fields_of(cls)}
    assert declared == {f.name for f in dataclasses.fields(cls)}, "a field without component()"
    for name, comp in fields_of(cls):
        if comp.ctype is CType.ENUM:
            assert isinstance(getattr(node, name), comp.enum)
            assert all(0 <= int(m) <= 255 for m in comp.enum)
    if cls is not M.HRoot:
        assert node.transform == GenOri()


def test_group_kinds_have_children_and_leaves_do_not():
    for cls in M.ALL_KINDS:
        has = "children" in dict(fields_of(cls))
        assert has == (cls in M.GROUP_KINDS), cls.KIND


def test_keyword_construction_reads_like_hwt():
    arm = M.Group(name="arm", transform=GenOri(translation=(0, 10, 0)), children=[M.Geom(name="g")])
    assert arm.children[0].name == "g" and arm.transform.translation == (0.0, 10.0, 0.0)
    root = M.HRoot(position="1 ly, 0, -2 m", children=[arm])
    assert root.position == M.UniverseCoord.of("1 ly", 0, "-2 m")


def test_single_precision_components_are_rounded_at_construction():
    g = M.Geom(color=(0.1, 0.2, 0.3), opacity=0.7)
    assert g.color == tuple(float(np.float32(v)) for v in (0.1, 0.2, 0.3))
    assert g.opacity == float(np.float32(0.7)) != 0.7
    r = M.RPath(points=[(0.1, 0.1, 0.2, 0.3, 0.9)])
    (row,) = r.points
    assert row[0] == 0.1  # the alpha column is double precision
    assert row[1:] == tuple(float(np.float32(v)) for v in (0.1, 0.2, 0.3, 0.9))
    assert GenOri(rotation=(0, 0, 0.1, 1)).rotation[2] == float(np.float32(0.1))
    assert M.Geom(opacity=1e39).opacity == math.inf  # beyond float32: IEEE rounding gives inf


def test_numpy_arrays_and_enum_names_are_accepted():
    p = M.PPath(points=np.array([[0, 1, 2, 3], [1, 4, 5, 6]]), waveform="one_shot_forward")
    assert p.points == ((0.0, 1.0, 2.0, 3.0), (1.0, 4.0, 5.0, 6.0))
    assert p.waveform is M.Waveform.ONE_SHOT_FORWARD
    assert M.Light(light_type=3).light_type is M.LightType.SPOT
    assert M.LOD(distances=np.array([3.0, 1.0])).distances == (3.0, 1.0)
    assert isinstance(M.Group(flags=0x300).flags, Flags)


@pytest.mark.parametrize("make,code", [
    (lambda: M.Geom(material_index=256), "HW-E-COMPONENT-RANGE"),
    (lambda: M.Geom(material_index=-1), "HW-E-COMPONENT-RANGE"),
    (lambda: M.Geom(color=(1, 1)), "HW-E-COMPONENT"),
    (lambda: M.Geom(opacity="x"), "HW-E-COMPONENT"),
    (lambda: M.Light(light_type="laser"), "HW-E-COMPONENT-ENUM"),
    (lambda: M.Light(light_type=9), "HW-E-COMPONENT-ENUM"),
    (lambda: M.PPath(points=[(0, 1, 2)]), "HW-E-COMPONENT"),
    (lambda: M.Group(children=[1]), "HW-E-COMPONENT"),
    (lambda: M.Instance(prototype="P"), "HW-E-COMPONENT"),
    (lambda: M.Group(transform=(0, 0, 0)), "HW-E-COMPONENT"),
    (lambda: M.Group(flags=-1), "HW-E-COMPONENT"),
    (lambda: M.Java(bytecode="text"), "HW-E-COMPONENT"),
    (lambda: M.Light(enabled=2), "HW-E-COMPONENT"),
    (lambda: M.Group(name=5), "HW-E-COMPONENT"),
    (lambda: M.HRoot(position="1 parsnip, 0, 0"), "HW-E-UCOORD-UNIT"),
    (lambda: M.PPath(points=None), "HW-E-COMPONENT"),
    (lambda: M.PPath(points=[5]), "HW-E-COMPONENT"),
    (lambda: M.LOD(distances=5.0), "HW-E-COMPONENT"),
    (lambda: M.Movie(frames="abc"), "HW-E-COMPONENT"),
    (lambda: M.Java(arguments=None), "HW-E-COMPONENT"),
])
def test_bad_values_raise_hwerror_naming_the_component(make, code):
    with pytest.raises(ValidationError) as info:
        make()
    assert info.value.code == code


def test_bad_value_names_kind_and_field():
    with pytest.raises(ValidationError) as info:
        M.Geom(material_index=300)
    assert info.value.where == "Geom.material_index"


def test_coerce_after_assignment():
    g = M.Geom()
    g.opacity = 0.1
    assert g.coerce().opacity == float(np.float32(0.1))


def test_repr_is_short_and_survives_cycles_and_depth():
    a = M.Group(name="a")
    j = M.Java(arguments=[a])
    a.children.append(j)
    assert repr(a) == "Group(name='a', children=[1 nodes])"
    assert "arguments=[1 nodes]" in repr(j)
    node = M.Group()
    for _ in range(50_000):
        node = M.Group(children=[node])
    assert repr(node) == "Group(children=[1 nodes])"


def test_nodes_compare_by_identity():
    assert M.Group() != M.Group()
    g = M.Group()
    assert g == g and len({g, M.Group()}) == 2
