"""Encoder round trips through hwtool's decoder: same oriented triangles, errors within bounds."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hwtool.compress.decoder import decode
from hwtool.compress.encoder import encode_mesh
from hwtool.compress.quantize import EncodeError, quantize_positions
from hwtool.model.geometry import BufferType, DataPresent


def oriented(tris: np.ndarray, keys: np.ndarray) -> list:
    """Sorted list of triangles as rotation-canonical tuples of per-vertex keys."""
    out = []
    for t in np.asarray(tris).tolist():
        k = [tuple(keys[i]) for i in t]
        out.append(min(tuple(k[r:] + k[:r]) for r in range(3)))
    return sorted(out)


def check_round_trip(positions, triangles, position_bits=16, **kw):
    em = encode_mesh(positions, triangles, position_bits=position_bits, **kw)
    d = decode(em.geometry)
    q, _, _ = quantize_positions(positions, position_bits)
    assert oriented(d.triangles, d.positions_fixed) == oriented(triangles, q)
    # every position within one quantum of its source (rounding: half a quantum per axis)
    model = d.positions * em.scale + em.center
    src = np.asarray(positions, float)
    # decoded vertex -> one source vertex with the same quantized position
    lookup = {tuple(p): i for i, p in enumerate(q.tolist())}
    idx = np.array([lookup[tuple(p)] for p in d.positions_fixed.tolist()])
    err = np.abs(model - src[idx]).max() if len(idx) else 0.0
    assert err <= em.stats["position_quantum"] * (1 + 1e-9)
    return em, d, idx


def sphere(level=3):
    m = trimesh.creation.icosphere(level)
    return np.asarray(m.vertices), np.asarray(m.faces), np.asarray(m.vertex_normals)


def grid(w=12, h=9):
    xs, ys = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    pos = np.stack([xs.ravel(), ys.ravel(), 0.1 * np.sin(xs.ravel())], axis=1)
    tris = []
    for j in range(h - 1):
        for i in range(w - 1):
            a = j * w + i
            tris += [(a, a + 1, a + w + 1), (a, a + w + 1, a + w)]
    return pos, np.array(tris)


@pytest.mark.parametrize("bits", [16, 11, 8, 3, 1])
def test_positions_only(bits):
    v, f, _ = sphere(3)
    em, _, _ = check_round_trip(v, f, position_bits=bits)
    assert em.geometry.buffer_type == BufferType.TRIANGLE
    assert em.geometry.data_present == DataPresent.NONE
    assert len(em.geometry.data) % 8 == 0


@pytest.mark.parametrize("normal_bits", range(7))
def test_normals_within_table_spacing(normal_bits):
    v, f, _ = sphere(3)
    rng = np.random.default_rng(normal_bits)
    n = rng.normal(size=v.shape)
    n[:6] = [(1, 0, 0), (0, -1, 0), (0, 0, 1), (1, 1, 1), (-1, 1, -1), (1, 1, 0)]  # specials, an edge
    n /= np.linalg.norm(n, axis=1)[:, None]
    em, d, idx = check_round_trip(v, f, normals=n, normal_bits=normal_bits)
    cos = np.einsum("ij,ij->i", d.normals, n[idx]) / np.linalg.norm(d.normals, axis=1)
    spacing = np.pi / 4 / 2 ** normal_bits    # the table's largest angular step
    assert np.arccos(np.clip(cos, -1, 1)).max() <= spacing
    assert em.geometry.data_present == DataPresent.NORMALS


def test_smooth_normals_mostly_relative():
    v, f, n = sphere(4)
    em, d, idx = check_round_trip(v, f, normals=n)
    relative = sum(1 for t in em.stats["tables"]["normal"] if not t[0])
    assert relative >= 1


@pytest.mark.parametrize("channels,bits", [(3, 8), (4, 8), (3, 4), (4, 15)])
def test_colors(channels, bits):
    v, f, _ = sphere(2)
    c = np.random.default_rng(channels).random((len(v), channels))
    em, d, idx = check_round_trip(v, f, colors=c, color_bits=bits)
    levels = (1 << bits) - 1
    decoded = d.colors * 32768.0 / (1 << (15 - bits)) / levels   # back to 0..1
    assert decoded.shape == (len(d.positions), channels)
    assert np.abs(decoded - c[idx]).max() <= 0.5 / levels + 1e-9
    assert bool(em.geometry.data_present & DataPresent.ALPHA) == (channels == 4)


def test_texcoords_in_color_slot():
    v, f, _ = sphere(2)
    uv = np.random.default_rng(5).random((len(v), 2))
    em, d, idx = check_round_trip(v, f, texcoords=uv, texcoord_bits=12)
    assert em.geometry.data_present & DataPresent.TEXCOORDS
    assert np.abs(d.texcoords - uv[idx]).max() <= 0.5 / 4096 + 1e-12


def test_normals_and_colors_together():
    v, f, n = sphere(3)
    c = np.random.default_rng(2).random((len(v), 3))
    check_round_trip(v, f, normals=n, colors=c)


def test_open_mesh_and_components():
    p, t = grid()
    check_round_trip(p, t)
    v, f, _ = sphere(2)
    both = np.concatenate([v, v + 3.0, p / 10 - 5])
    tris = np.concatenate([f, f + len(v), t + 2 * len(v)])
    em, _, _ = check_round_trip(both, tris)
    assert em.stats["triangles"] == len(tris)


def test_non_manifold_duplicate_and_flipped():
    pos = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (1, 1, 1)], float)
    tris = np.array([(0, 1, 2), (1, 0, 3), (0, 1, 4),     # three triangles on edge 0-1
                     (0, 1, 2), (2, 1, 0),                # a duplicate and a flipped copy
                     (2, 4, 5), (3, 4, 5)])
    check_round_trip(pos, tris)


def test_degenerate_triangles_dropped_and_counted():
    v, f, _ = sphere(1)
    bad = np.array([(0, 0, 1), (2, 3, 3)])
    em = encode_mesh(v, np.concatenate([f, bad]))
    assert em.stats["dropped_degenerate"] == 2
    assert len(decode(em.geometry).triangles) == len(f)


def test_hard_edges_split_vertices():
    box = trimesh.creation.box()
    v = np.asarray(box.vertices)[np.asarray(box.faces).ravel()]
    f = np.arange(len(v)).reshape(-1, 3)
    n = np.repeat(np.asarray(box.face_normals), 3, axis=0)
    em, d, _ = check_round_trip(v, f, normals=n)
    q, _, _ = quantize_positions(v, 16)
    dkeys = np.concatenate([d.positions_fixed, np.rint(d.normals * 1000)], axis=1).astype(int)
    skeys = np.concatenate([q, np.rint(n * 1000)], axis=1).astype(int)
    assert oriented(d.triangles, dkeys) == oriented(f, skeys)     # each corner keeps its face normal


def test_single_triangle_and_empty():
    check_round_trip(np.eye(3), np.array([(0, 1, 2)]))
    em = encode_mesh(np.eye(3), np.zeros((0, 3), int))
    assert decode(em.geometry).triangles.shape == (0, 3)


def test_lines_and_points():
    pos = np.random.default_rng(0).random((12, 3))
    segs = np.array([(0, 1), (1, 2), (2, 3), (5, 6), (6, 7), (3, 4), (0, 9), (9, 0)])
    em = encode_mesh(pos, lines=segs)
    d = decode(em.geometry)
    q, _, _ = quantize_positions(pos, 16)
    key = lambda pairs, k: sorted(tuple(tuple(k[i]) for i in s) for s in np.asarray(pairs).tolist())
    assert key(d.lines, d.positions_fixed) == key(segs, q)
    assert em.geometry.buffer_type == BufferType.LINE
    pts = np.array([0, 1, 2, 3, 4, 5, 3, 2, 11])
    em = encode_mesh(pos, points=pts, normals=pos - 0.5)
    d = decode(em.geometry)
    assert [tuple(d.positions_fixed[i]) for i in d.points] == [tuple(q[i]) for i in pts]
    assert em.stats["mesh_references"] >= 1          # the repeated points come from the buffer


def test_deterministic():
    v, f, n = sphere(3)
    a = encode_mesh(v, f, normals=n).geometry.data
    b = encode_mesh(v.copy(), f.copy(), normals=n.copy()).geometry.data
    assert a == b


def test_bunny_fixture_beats_java3d_and_reuses_buffer(fixtures_dir):
    mesh = trimesh.load(fixtures_dir / "meshes" / "bun_zipper.ply", process=False)
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    n = np.asarray(mesh.vertex_normals)
    em, _, _ = check_round_trip(v, f, normals=n)
    # Java 3D: 51.9 bits/triangle and about one vertex command per triangle (issue 3)
    assert em.stats["bits_per_primitive"] < 51.9
    assert em.stats["vertex_commands_per_primitive"] < 0.9
    assert em.stats["mesh_references_per_primitive"] > 0.3


@pytest.mark.parametrize("kwargs,code", [
    (dict(positions=np.zeros((3, 2)), triangles=[(0, 1, 2)]), "HW-E-ENCODE-SHAPE"),
    (dict(positions=np.eye(3), triangles=[(0, 1, 3)]), "HW-E-ENCODE-INDEX"),
    (dict(positions=np.full((3, 3), np.nan), triangles=[(0, 1, 2)]), "HW-E-ENCODE-VALUE"),
    (dict(positions=np.eye(3), triangles=[(0, 1, 2)], position_bits=17), "HW-E-ENCODE-BITS"),
    (dict(positions=np.eye(3), triangles=[(0, 1, 2)], normal_bits=7, normals=np.eye(3)), "HW-E-ENCODE-BITS"),
    (dict(positions=np.eye(3), triangles=[(0, 1, 2)], normals=np.eye(2)), "HW-E-ENCODE-SHAPE"),
    (dict(positions=np.eye(3), triangles=[(0, 1, 2)], lines=[(0, 1)]), "HW-E-ENCODE-ARGS"),
])
def test_bad_input_is_an_hw_error(kwargs, code):
    positions = kwargs.pop("positions")
    triangles = kwargs.pop("triangles")
    with pytest.raises(EncodeError) as info:
        encode_mesh(positions, triangles, **kwargs)
    assert info.value.code == code


def two_scales():
    """A fine sphere and a far coarser one in one stream: the delta statistics change."""
    fine, ff, _ = sphere(5)
    coarse, cf, _ = sphere(3)
    pos = np.concatenate([fine * 0.05, coarse * 3.0 + 4.0])
    tris = np.concatenate([ff, cf + len(fine)])
    return pos, tris


def test_tables_are_re_chosen_mid_stream_where_it_pays(monkeypatch):
    import hwtool.compress.encoder as encoder_module
    pos, tris = two_scales()
    monkeypatch.setattr(encoder_module, "RETABLE_BLOCK", 4096)
    em, _, _ = check_round_trip(pos, tris)
    assert em.stats["table_segments"]["position"] >= 2
    monkeypatch.setattr(encoder_module, "RETABLE_BLOCK", 1 << 30)      # one table for everything
    single = encode_mesh(pos, tris)
    assert single.stats["table_segments"]["position"] == 1
    assert len(em.geometry.data) < len(single.geometry.data)


def test_sixteen_color_bits_mean_all_fifteen_the_fixed_point_has():
    v, f, _ = sphere(1)
    c = np.random.default_rng(9).random((len(v), 3))
    a = encode_mesh(v, f, colors=c, color_bits=16)
    assert a.geometry.data == encode_mesh(v, f, colors=c, color_bits=15).geometry.data
    assert a.stats["color_bits"] == 15
