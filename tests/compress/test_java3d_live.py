"""Live cross-check: Java 3D's decoder gives back the triangles hwtool's encoder wrote.

Runs the peer harness (`decompress-raw ... --fixed`) on streams hwtool writes and
compares, in decode order, Java 3D's triangles (s.15 positions, normals, colors)
with hwtool's own decoding and with the source mesh: same set, same orientation,
positions within one quantum.  Skips when Java or the harness is absent.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from hwtool.compress.decoder import decode
from hwtool.compress.encoder import encode_mesh
from hwtool.compress.quantize import quantize_positions

pytestmark = pytest.mark.java3d


def java3d_decode(java3d, tmp_path, geometry, name):
    """Java 3D's decoding: (triangles (T,3,3) s.15, normals (T,3,3) or None, colors, lines, points)."""
    raw = tmp_path / f"{name}.bin"
    header = tmp_path / f"{name}.json"
    out = tmp_path / f"{name}.obj"
    raw.write_bytes(geometry.data)
    header.write_text(json.dumps({"bufferType": int(geometry.buffer_type),
                                  "bufferDataPresent": int(geometry.data_present) & 7,
                                  "size": len(geometry.data)}))
    java3d("decompress-raw", raw, header, out, "--fixed")
    verts, normals, colors, faces, lines, points = [], [], [], [], [], []
    for line in out.read_text().splitlines():
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if parts[0] == "v":
            verts.append([int(float(x)) for x in parts[1:4]])
            if len(parts) > 4:
                colors.append([int(float(x)) for x in parts[4:]])
        elif parts[0] == "vn":
            normals.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            faces.append([int(x.split("/")[0]) - 1 for x in parts[1:4]])
        elif parts[0] == "l":
            ids = [int(x) - 1 for x in parts[1:]]
            lines += list(zip(ids[:-1], ids[1:]))
        elif parts[0] == "p":
            points += [int(x) - 1 for x in parts[1:]]
    v = np.array(verts, dtype=np.int64).reshape(-1, 3)
    f = np.array(faces, dtype=np.int64).reshape(-1, 3)
    n = np.array(normals).reshape(-1, 3) if normals else None
    c = np.array(colors, dtype=np.int64) if colors else None
    return v, f, n, c, np.array(lines, dtype=np.int64).reshape(-1, 2), np.array(points, dtype=np.int64)


def oriented(corners):
    return sorted(min(tuple(t[r:] + t[:r]) for r in range(3)) for t in corners)


def cross_check(java3d, tmp_path, name, positions, triangles, **kw):
    em = encode_mesh(positions, triangles, **kw)
    ours = decode(em.geometry)
    jv, jf, jn, jc, _, _ = java3d_decode(java3d, tmp_path, em.geometry, name)
    java_tris = [tuple(tuple(jv[i]) for i in t) for t in jf.tolist()]
    our_tris = [tuple(tuple(ours.positions_fixed[i]) for i in t) for t in ours.triangles.tolist()]
    assert java_tris == our_tris                         # identical, in decode order
    q, _, _ = quantize_positions(positions, kw.get("position_bits", 16))
    source = [tuple(tuple(q[i]) for i in t) for t in np.asarray(triangles).tolist()]
    assert oriented(java_tris) == oriented(source)       # same set, same orientation
    model = jv / 32768.0 * em.scale + em.center
    lookup = {tuple(p): i for i, p in enumerate(q.tolist())}
    idx = np.array([lookup[tuple(p)] for p in jv.tolist()])
    assert np.abs(model - np.asarray(positions)[idx]).max() <= em.stats["position_quantum"]
    if "normals" in kw:
        ours_n = ours.normals[ours.triangles.reshape(-1)]
        assert np.abs(jn - ours_n).max() < 1e-3
    if "colors" in kw:
        ours_c = ours.colors_fixed[ours.triangles.reshape(-1)][:, :jc.shape[1]]
        assert (jc[:, :3] == ours_c[:, :3]).all()
    return em


def sphere(level):
    m = trimesh.creation.icosphere(level)
    return np.asarray(m.vertices), np.asarray(m.faces), np.asarray(m.vertex_normals)


def test_sphere_positions_only(java3d, tmp_path):
    v, f, _ = sphere(3)
    cross_check(java3d, tmp_path, "sphere", v, f)
    cross_check(java3d, tmp_path, "sphere10", v, f, position_bits=10)


def test_sphere_with_normals(java3d, tmp_path):
    v, f, n = sphere(3)
    cross_check(java3d, tmp_path, "sphere_n", v, f, normals=n)
    cross_check(java3d, tmp_path, "sphere_n3", v, f, normals=n, normal_bits=3, position_bits=11)


def test_special_and_random_normals(java3d, tmp_path):
    v, f, _ = sphere(2)
    n = np.random.default_rng(3).normal(size=v.shape)
    n[:8] = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, 0, -1), (1, 1, 1), (-1, -1, 1), (1, 1, 0), (0, 1, 1)]
    cross_check(java3d, tmp_path, "sphere_rn", v, f, normals=n)


def test_colors_rgb_and_rgba(java3d, tmp_path):
    v, f, n = sphere(2)
    rng = np.random.default_rng(1)
    cross_check(java3d, tmp_path, "sphere_c3", v, f, colors=rng.random((len(v), 3)))
    cross_check(java3d, tmp_path, "sphere_c4", v, f, colors=rng.random((len(v), 4)), normals=n)


def test_open_non_manifold_and_hard_edges(java3d, tmp_path):
    xs, ys = np.meshgrid(np.arange(20.0), np.arange(7.0))
    pos = np.stack([xs.ravel(), ys.ravel(), np.cos(xs.ravel())], axis=1)
    w = 20
    tris = [(j * w + i, j * w + i + 1, (j + 1) * w + i + 1) for j in range(6) for i in range(w - 1)]
    tris += [(j * w + i, (j + 1) * w + i + 1, (j + 1) * w + i) for j in range(6) for i in range(w - 1)]
    tris += [(0, 1, 41), (1, 0, 42), (5, 6, 7)]           # non-manifold edge, a stray triangle
    cross_check(java3d, tmp_path, "grid", pos, np.array(tris))
    same = np.tile([0.0, 0.6, 0.8], (len(pos), 1))      # zero normal deltas: a 0-bit token
    em = cross_check(java3d, tmp_path, "grid_flat", pos, np.array(tris), normals=same)
    assert (0, 0, 0) in [t[:3] for t in em.stats["tables"]["normal"]]
    box = trimesh.creation.box()
    v = np.asarray(box.vertices)[np.asarray(box.faces).ravel()]
    n = np.repeat(np.asarray(box.face_normals), 3, axis=0)
    cross_check(java3d, tmp_path, "box_flat", v, np.arange(len(v)).reshape(-1, 3), normals=n)


def test_bunny(java3d, tmp_path, fixtures_dir):
    mesh = trimesh.load(fixtures_dir / "meshes" / "bun_zipper.ply", process=False)
    cross_check(java3d, tmp_path, "bunny", np.asarray(mesh.vertices), np.asarray(mesh.faces),
                normals=np.asarray(mesh.vertex_normals), position_bits=11)


def test_lines_and_points(java3d, tmp_path):
    pos = np.random.default_rng(0).random((12, 3))
    segs = np.array([(0, 1), (1, 2), (2, 3), (5, 6), (6, 7), (3, 4), (0, 9)])
    em = encode_mesh(pos, lines=segs)
    jv, _, _, _, jl, _ = java3d_decode(java3d, tmp_path, em.geometry, "lines")
    q, _, _ = quantize_positions(pos, 16)
    got = sorted(tuple(tuple(jv[i]) for i in s) for s in jl.tolist())
    assert got == sorted(tuple(tuple(q[i]) for i in s) for s in segs.tolist())
    pts = np.array([0, 1, 2, 3, 4, 5, 3, 2, 11])
    em = encode_mesh(pos, points=pts, normals=pos - 0.5)
    jv, _, _, _, _, jp = java3d_decode(java3d, tmp_path, em.geometry, "points")
    assert [tuple(jv[i]) for i in jp] == [tuple(q[i]) for i in pts]


def test_tables_re_chosen_mid_stream(java3d, tmp_path, monkeypatch):
    import hwtool.compress.encoder as encoder_module
    monkeypatch.setattr(encoder_module, "RETABLE_BLOCK", 4096)
    fine = trimesh.creation.icosphere(5)
    coarse = trimesh.creation.icosphere(3)
    pos = np.concatenate([np.asarray(fine.vertices) * 0.05, np.asarray(coarse.vertices) * 3.0 + 4.0])
    tris = np.concatenate([fine.faces, coarse.faces + len(fine.vertices)])
    normals = np.concatenate([fine.vertex_normals, coarse.vertex_normals])
    em = cross_check(java3d, tmp_path, "retable", pos, tris, normals=normals)
    assert em.stats["table_segments"]["position"] >= 2
