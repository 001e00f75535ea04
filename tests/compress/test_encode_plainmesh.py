"""Plain-mesh importer (.ply/.stl/.off) to a Geom under a Group under an HRoot."""

from __future__ import annotations

import struct

import numpy as np
import pytest
import trimesh

from hwtool.compress.geom import decode_geom, make_geom
from hwtool.diagnostics import Diagnostics
from hwtool.errors import FormatError
from hwtool.importers.plainmesh import read
from hwtool.model import Geom, Group, HRoot
from hwtool.options import ConvertOptions


def geom_of(scene) -> Geom:
    root = scene.roots[0]
    assert isinstance(root, HRoot)
    group = root.children[0]
    assert isinstance(group, Group)
    geom = group.children[0]
    assert isinstance(geom, Geom)
    return geom


def test_bunny_ply_says_normals_were_computed(fixtures_dir):
    diag = Diagnostics(echo=False)
    scene = read(fixtures_dir / "meshes" / "bun_zipper.ply", ConvertOptions(position_bits=12), diag)
    geom = geom_of(scene)
    assert geom.name == "bun_zipper"
    assert [i.code for i in diag.issues] == ["HW-I-NORMALS-COMPUTED"]
    decoded = decode_geom(geom)
    source = trimesh.load(fixtures_dir / "meshes" / "bun_zipper.ply", process=False)
    assert len(decoded.triangles) == len(source.faces)
    # positions in file units (the Group holds the metres -> centimetres scale)
    quantum = (1 << 4) / 32768 * geom.transform.scale
    lo, hi = decoded.positions.min(axis=0), decoded.positions.max(axis=0)
    assert np.allclose(lo, source.vertices.min(axis=0), atol=quantum)
    assert np.allclose(hi, source.vertices.max(axis=0), atol=quantum)
    assert scene.roots[0].children[0].transform.scale == 100.0


def write_ascii_ply(path, vertices, faces, normals=None, colors=None):
    head = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}",
            "property float x", "property float y", "property float z"]
    if normals is not None:
        head += ["property float nx", "property float ny", "property float nz"]
    if colors is not None:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
    head += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    rows = []
    for i, v in enumerate(vertices):
        row = [*map(str, v)]
        if normals is not None:
            row += map(str, normals[i])
        if colors is not None:
            row += map(str, colors[i])
        rows.append(" ".join(row))
    rows += ["3 " + " ".join(map(str, f)) for f in faces]
    path.write_text("\n".join(head + rows) + "\n")


def test_ply_normals_and_colors_are_kept(tmp_path):
    m = trimesh.creation.icosphere(2)
    n = -np.asarray(m.vertex_normals)                        # deliberately not the computed ones
    c = (np.arange(len(m.vertices))[:, None] * [3, 5, 7]) % 256
    write_ascii_ply(tmp_path / "s.ply", m.vertices, m.faces, normals=n, colors=c)
    diag = Diagnostics(echo=False)
    geom = geom_of(read(tmp_path / "s.ply", ConvertOptions(), diag))
    assert diag.issues == []
    d = decode_geom(geom)
    idx = np.argmin(((d.positions[:, None] - m.vertices[None]) ** 2).sum(-1), axis=1)
    assert np.degrees(np.arccos(np.clip((d.normals * n[idx]).sum(1), -1, 1))).max() < 1.0
    assert np.abs(d.colors[:, :3] - c[idx] / 255).max() < 1 / 255


def test_stl_soup_is_merged_so_vertices_are_shared(tmp_path):
    m = trimesh.creation.icosphere(2)
    m.export(tmp_path / "s.stl")
    diag = Diagnostics(echo=False)
    geom = geom_of(read(tmp_path / "s.stl", ConvertOptions(), diag))
    d = decode_geom(geom)
    assert len(d.triangles) == len(m.faces)
    assert len(np.unique(d.positions, axis=0)) == len(m.vertices)   # merged corners
    assert len(d.vertex_order) < 2 * len(m.faces)                     # shared, not 3 per triangle
    assert "HW-I-NORMALS-COMPUTED" in [i.code for i in diag.issues]


def test_off_and_point_cloud(tmp_path):
    (tmp_path / "t.off").write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")
    d = decode_geom(geom_of(read(tmp_path / "t.off", ConvertOptions(), Diagnostics(echo=False))))
    assert len(d.triangles) == 2 and np.allclose(d.normals, [0, 0, 1], atol=1e-3)
    (tmp_path / "p.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                    "property float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 2 0\n")
    diag = Diagnostics(echo=False)
    d = decode_geom(geom_of(read(tmp_path / "p.ply", ConvertOptions(), diag)))
    assert len(d.points) == 3 and "HW-I-MESH-POINTS" in [i.code for i in diag.issues]


@pytest.mark.parametrize("name,content", [
    ("bad.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n"),
    ("bad.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"),
    ("bad.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n"),
    ("empty.stl", b""),
    ("trunc.stl", b"\0" * 80 + struct.pack("<I", 1000) + b"\0" * 50),
    ("nan.off", b"OFF\n3 1 0\nnan 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
])
def test_malformed_files_are_one_line_format_errors(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(FormatError) as info:
        read(path, ConvertOptions(), Diagnostics(echo=False))
    line = info.value.one_line()
    assert "\n" not in line and name in line


def test_make_geom_and_decode_geom_are_inverse_up_to_a_quantum():
    m = trimesh.creation.icosphere(2)
    v = np.asarray(m.vertices) * 7.0 + [100.0, -3.0, 2.0]
    geom = make_geom(v, m.faces, normals=m.vertex_normals, name="ball", color=(1, 0, 0),
                     position_bits=10)
    assert geom.name == "ball" and geom.color == (1.0, 0.0, 0.0)
    assert geom.transform.translation == pytest.approx((100.0, -3.0, 2.0))
    d = decode_geom(geom)
    quantum = (1 << 6) / 32768 * geom.transform.scale
    err = np.abs(d.positions[:, None] - v[None]).max(-1).min(1)
    assert err.max() <= quantum
