"""The .cg container (compressed-geometry.md section 13): read, write, hostile input."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from hwtool import api
from hwtool.compress.cgfile import build_cg, parse_cg, read_scene, write_scene
from hwtool.compress.decoder import decode
from hwtool.diagnostics import Diagnostics
from hwtool.errors import FormatError
from hwtool.model import BufferType, CompressedGeometry, DataPresent, Geom, GenOri, Group, HRoot, Scene
from hwtool.options import ConvertOptions

CG = Path(__file__).resolve().parents[2] / "fixtures" / "cg"
GOLDEN = sorted(CG.glob("*.cg"))


def _objects(name):
    return parse_cg((CG / f"{name}.cg").read_bytes()).objects


@pytest.mark.parametrize("path", GOLDEN, ids=lambda p: p.stem)
def test_java3d_files_rebuild_byte_for_byte(path):
    data = path.read_bytes()
    f = parse_cg(data)
    assert f.trailing_bytes == 0 and len(f.objects) == (40 if path.stem == "random_streams" else 1)
    assert build_cg(f.objects) == data


def test_descriptor_and_flags():
    (cg,) = _objects("quad_color")
    assert cg.buffer_type == BufferType.TRIANGLE
    assert cg.data_present == DataPresent.COLORS | DataPresent.ALPHA
    assert _objects("tetra_normals")[0].data_present == DataPresent.NORMALS


def _multi():
    streams = [_objects("quad")[0], _objects("tetra_normals")[0], _objects("quad_color")[0]]
    odd = CompressedGeometry(buffer_type=BufferType.POINT, data_present=DataPresent.NORMALS,
                             data=streams[0].data[:-4] + b"\x00\x00\x00", version=(0, 9, 1))
    return streams + [odd]


def test_multiple_objects_round_trip():
    objs = _multi()
    data = build_cg(objs)
    (directory,) = struct.unpack_from(">q", data, 24)
    assert directory % 8 == 0 and len(data) == directory + 8 * len(objs)
    back = parse_cg(data)
    assert back.version == (1, 0, 2) and len(back.objects) == 4
    for a, b in zip(objs, back.objects):
        assert (a.buffer_type, a.data_present, a.data) == (b.buffer_type, b.data_present, b.data)


def test_every_prefix_and_trailing_bytes():
    data = build_cg(_multi())
    for n in range(len(data)):
        with pytest.raises(FormatError) as e:
            parse_cg(data[:n])
        assert e.value.where.startswith("byte ")
    assert parse_cg(data + b"\x00" * 5).trailing_bytes == 5


@pytest.mark.parametrize("offset, value, code", [
    (0, b"\xba\xdd\xfa\xb5", "HW-E-CG-MAGIC"),
    (16, struct.pack(">i", -1), "HW-E-CG-COUNT"),
    (16, struct.pack(">i", 1000), "HW-E-CG-TRUNCATED"),
    (24, struct.pack(">q", 8), "HW-E-CG-TRUNCATED"),
    (32, struct.pack(">i", 10**6), "HW-E-CG-TRUNCATED"),
    (36, struct.pack(">i", 0), "HW-E-CG-DESCRIPTOR"),
    (36, struct.pack(">i", 0x23), "HW-E-CG-DESCRIPTOR"),
])
def test_corrupt_headers(offset, value, code):
    data = bytearray((CG / "quad.cg").read_bytes())
    data[offset:offset + len(value)] = value
    with pytest.raises(FormatError) as e:
        parse_cg(bytes(data))
    assert e.value.code == code and e.value.where.startswith("byte ")


def test_directory_entry_outside_the_blocks():
    data = bytearray((CG / "quad.cg").read_bytes())
    data[72:80] = struct.pack(">q", 70)
    with pytest.raises(FormatError) as e:
        parse_cg(bytes(data))
    assert e.value.code == "HW-E-CG-OFFSET" and e.value.where == "byte 72"


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200), st.integers(0, 199))
def test_garbage(tail, cut):
    head = (CG / "tetra_normals.cg").read_bytes()
    for data in (tail, head[:cut] + tail, b"\xba\xdd\xfa\xb4" + tail):
        try:
            parse_cg(data)
        except FormatError:
            pass


def test_read_scene_makes_root_group_geoms(tmp_path):
    path = tmp_path / "multi.cg"
    path.write_bytes(build_cg(_multi()) + b"\x00")
    diag = Diagnostics(echo=False)
    scene = read_scene(path, ConvertOptions(), diag)
    (root,) = scene.roots
    assert isinstance(root, HRoot) and len(root.children) == 1
    (group,) = root.children
    assert isinstance(group, Group) and [type(g) for g in group.children] == [Geom] * 4
    assert all(g.transform.is_identity() for g in group.children)
    assert [i.code for i in diag.warnings] == ["HW-W-CG-TRAILING"]
    assert decode(group.children[1].geometry).vertex_count == 12


def test_write_scene_warns_about_dropped_transforms(tmp_path):
    geoms = [Geom(name="a", geometry=_objects("quad")[0]),
             Geom(name="b", geometry=_objects("cube")[0], transform=GenOri(translation=(1, 2, 3), scale=2.0))]
    scene = Scene([HRoot(children=[Group(children=geoms)])])
    diag = Diagnostics(echo=False)
    out = tmp_path / "out.cg"
    stats = write_scene(scene, out, ConvertOptions(), diag)
    assert stats["objects"] == 2 and stats["bytes"] == out.stat().st_size
    assert "HW-W-CG-TRANSFORM-DROPPED" in [i.code for i in diag.warnings]
    back = parse_cg(out.read_bytes())
    assert [o.data for o in back.objects] == [g.geometry.data for g in geoms]


def test_registry_convert_cg_to_cg(tmp_path):
    src = CG / "sphere_cn.cg"
    out = tmp_path / "copy.cg"
    api.convert(src, out)
    assert out.read_bytes() == src.read_bytes()


def test_live_java3d_reads_hwtool_files(java3d, tmp_path):
    """Java 3D's CompressedGeometryFile reads a multi-object file written by hwtool."""
    path = tmp_path / "multi.cg"
    objs = _multi()[:3]
    path.write_bytes(build_cg(objs))
    info = json.loads(java3d("info", path).stdout)
    assert info["file"]["object_count"] == 3 and info["file"]["directory"] == [32, 72, 144]
    assert [o["header"]["bufferDataPresent"] for o in info["objects"]] == [0, 1, 6]
    assert [o["decode"]["triangles"] for o in info["objects"]] == [len(decode(o).triangles) for o in objs]
    obj_out = tmp_path / "o.obj"
    java3d("decompress", path, obj_out, "--object", 1, "--fixed")
    tris = [line for line in obj_out.read_text().splitlines() if line.startswith("f ")]
    assert len(tris) == len(decode(objs[1]).triangles)
