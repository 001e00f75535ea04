"""OBJ+MTL exporter: geometry at time 0, materials and textures, .cg streams in normalized coordinates."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.api import convert
from hwtool.compress.decoder import decode
from hwtool.compress.cgfile import read_cg
from hwtool.diagnostics import Diagnostics
from hwtool.exporters import obj
from hwtool.options import ConvertOptions

from . import reference, scenes


def parse_obj(path):
    """Objects -> (positions, faces) with 0-based indices into the file's global vertex list."""
    verts, objects, current = [], {}, None
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(v) for v in parts[1:4]])
        elif parts[0] == "o":
            current = objects.setdefault(line[2:], [])
        elif parts[0] == "f":
            current.append([int(p.split("/")[0]) - 1 for p in parts[1:]])
    return np.array(verts), {k: np.array(v) for k, v in objects.items()}


def test_time_zero_geometry_in_metres(tmp_path):
    path = tmp_path / "showcase.obj"
    stats = obj.write(scenes.showcase(), path, ConvertOptions(), Diagnostics(echo=False))
    verts, objects = parse_obj(path)
    ref = reference.drawn_geoms(scenes.showcase(), 0.0)
    # every drawn Geom at time 0 (the finest LOD, the TLoop's first frame, both instances)
    assert sorted(objects) == sorted(["spinner", "mover/box_a", "scaled/box_b", "textured", "detail",
                                      "frames/frame0", "glow"])
    drawn = sum(len(v) for v in ref.values())
    assert stats["objects"] == drawn == 7
    ball = verts[np.unique(objects["spinner"])] * 100.0
    assert np.abs(ball - ref["ball"][0]).max() < 1e-4
    assert stats["unit_cm"] == 100.0


def test_materials_and_texture_files(tmp_path):
    path = tmp_path / "showcase.obj"
    obj.write(scenes.showcase(), path, ConvertOptions(), Diagnostics(echo=False))
    mtl = (tmp_path / "showcase.mtl").read_text()
    assert "newmtl plastic" in mtl and "Ns 20" in mtl
    assert "map_Kd showcase_0.png" in mtl
    assert (tmp_path / "showcase_0.png").read_bytes() == scenes.checker_png()
    text = path.read_text()
    assert text.startswith("# written by hwtool") and "mtllib showcase.mtl" in text
    assert "vt " in text and "vn " in text


def test_cg_source_keeps_normalized_coordinates(tmp_path, fixtures_dir):
    src = fixtures_dir / "cg" / "sphere_p10n4.cg"
    out = tmp_path / "sphere.obj"
    convert(src, out, ConvertOptions(), Diagnostics(echo=False))
    verts, objects = parse_obj(out)
    decoded = decode(read_cg(src).objects[0])
    assert np.abs(verts - decoded.positions).max() < 1e-8
    (faces,) = objects.values()
    assert np.array_equal(faces, decoded.triangles)


def test_deterministic(tmp_path):
    a, b = tmp_path / "a.obj", tmp_path / "b.obj"
    obj.write(scenes.showcase(), a, ConvertOptions(), Diagnostics(echo=False))
    obj.write(scenes.showcase(), b, ConvertOptions(), Diagnostics(echo=False))
    assert a.read_text().replace("a.mtl", "X") == b.read_text().replace("b.mtl", "X")


@pytest.mark.parametrize("fixture", ["khronos/Box/glTF-Binary/Box.glb",
                                     "blender-io/02_shared_mesh/02_shared_mesh.gltf"])
def test_gltf_to_obj_triangle_counts(tmp_path, fixtures_dir, fixture):
    src = fixtures_dir / "gltf" / fixture
    if not src.exists():
        pytest.skip("fixture not present")
    out = tmp_path / "out.obj"
    stats = convert(src, out, ConvertOptions(), Diagnostics(echo=False))
    _, objects = parse_obj(out)
    assert sum(len(f) for f in objects.values()) == stats["triangles"] > 0
