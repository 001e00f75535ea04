"""The rollout walk (`meshbuilder_rollout.rollout_walk`) and its use in `build_mesh`: the same
triangles in their own orientation, valid buffer references, fewer vertices sent on a CAD
part, the same sequence on every run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from hwtool.compress import meshbuilder
from hwtool.compress.meshbuilder import _greedy_order, build_mesh, triangles_of
from hwtool.compress.meshbuilder_buffer import assign_buffer
from hwtool.compress.meshbuilder_greedy import greedy_walk
from hwtool.compress.meshbuilder_rollout import rollout_walk
from test_meshbuilder_repair import oriented, references_valid

TRAY = Path(__file__).resolve().parents[2] / "fixtures" / "meshes" / "1002_tray_bottom.npz"


def tray():
    """1002_tray_bottom.STL (genus 23, fan-triangulated planar faces), merged by position."""
    data = np.load(TRAY)
    return data["positions"], np.ascontiguousarray(data["triangles"], dtype=np.int32)


def meshes():
    ico = trimesh.creation.icosphere(3)
    yield np.asarray(ico.vertices), np.ascontiguousarray(ico.faces, dtype=np.int32)
    cyl = trimesh.creation.cylinder(1, 3, sections=40)      # fan caps: hubs of valence 40
    cyl.merge_vertices()
    yield np.asarray(cyl.vertices), np.ascontiguousarray(cyl.faces, dtype=np.int32)
    # two components, a duplicate and a flipped copy: strips end at each
    torus = trimesh.creation.torus(1, 0.3)
    t2 = np.ascontiguousarray(torus.faces, dtype=np.int32)
    n = len(ico.vertices)
    extra = np.array([t2[0], t2[0], t2[5][::-1]], np.int32)
    yield (np.concatenate([ico.vertices, torus.vertices]),
           np.concatenate([ico.faces, t2 + n, extra + n]).astype(np.int32))
    yield tray()


@pytest.mark.parametrize("case", range(4))
@pytest.mark.parametrize("horizon,starts", [(32, 17), (8, 3)])
def test_rollout_walk_keeps_every_triangle(case, horizon, starts):
    v, f = list(meshes())[case]
    n = np.int32(len(v))
    vertex, code = rollout_walk(f, n, _greedy_order(f, v, len(v)), np.int64(13), np.int64(horizon),
                                np.int64(starts))
    assert oriented(triangles_of(vertex, code)) == oriented(f)
    assert references_valid(vertex, *assign_buffer(vertex, n))


@pytest.mark.parametrize("seed", range(12))
def test_rollout_walk_on_triangle_soups(seed):
    """Random triangles over few vertices (non-manifold edges, duplicates, flipped copies,
    isolated pieces): still every triangle once, in its own orientation."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 60))
    t = rng.integers(0, n, size=(int(rng.integers(1, 250)), 3))
    t = np.ascontiguousarray(t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])],
                             dtype=np.int32)
    order = _greedy_order(t, rng.random((n, 3)), n)
    vertex, code = rollout_walk(t, np.int32(n), order, np.int64(13), np.int64(32), np.int64(17))
    assert oriented(triangles_of(vertex, code)) == oriented(t)
    assert references_valid(vertex, *assign_buffer(vertex, np.int32(n)))


def test_rollouts_send_fewer_than_the_greedy_rules():
    """On the tray the rollouts' choices send fewer vertices than greedy_walk's fixed rules
    (0.62 against 0.58 vertex commands per triangle when measured)."""
    v, f = tray()
    n = np.int32(len(v))
    order = _greedy_order(f, v, len(v))
    greedy = assign_buffer(greedy_walk(f, n, order, np.int64(13), np.int64(1 << 30))[0], n)[0]
    rolled = assign_buffer(rollout_walk(f, n, order, np.int64(13), np.int64(32), np.int64(17))[0], n)[0]
    assert (~rolled).sum() < 0.97 * (~greedy).sum()


def test_build_mesh_rolls_out_cad_parts(monkeypatch):
    """build_mesh keeps the rollout walk on the tray: the same triangles, valid references,
    fewer sends than without it, and the same sequence on a second run."""
    v, f = tray()
    vertex, code, is_ref, ref_index, push = build_mesh(f, len(v), v)
    assert oriented(triangles_of(vertex, code)) == oriented(f)
    assert references_valid(vertex, is_ref, ref_index, push)
    again = build_mesh(f, len(v), v)
    assert all(np.array_equal(a, b) for a, b in zip((vertex, code, is_ref, ref_index, push), again))
    monkeypatch.setattr(meshbuilder, "ROLLOUT_MAX_TRIANGLES", 0)
    without = build_mesh(f, len(v), v)[2]
    assert (~is_ref).sum() < (~without).sum()


def test_build_mesh_rolls_out_fan_caps_of_any_valence(monkeypatch):
    """A cylinder whose fan caps have 200 triangles (above GREEDY_MAX_VALENCE) gets the
    rollout walk: fewer sends than without it, the same triangles."""
    cyl = trimesh.creation.cylinder(1, 3, sections=200)
    cyl.merge_vertices()
    v, f = np.asarray(cyl.vertices), np.ascontiguousarray(cyl.faces, dtype=np.int32)
    assert np.bincount(f.reshape(-1)).max() > meshbuilder.GREEDY_MAX_VALENCE
    vertex, code, is_ref, ref_index, push = build_mesh(f, len(v), v)
    assert oriented(triangles_of(vertex, code)) == oriented(f)
    assert references_valid(vertex, is_ref, ref_index, push)
    monkeypatch.setattr(meshbuilder, "ROLLOUT_MAX_TRIANGLES", 0)
    assert (~is_ref).sum() < (~build_mesh(f, len(v), v)[2]).sum()


def test_crowded_edges_of_high_valence_skip_the_rollouts(monkeypatch):
    """Triangles on one edge beyond GREEDY_MAX_VALENCE (a 'book', where the walk's scans of
    non-manifold edges are quadratic) do not enter the rollout walk; the triangles still
    come out once each."""
    from hwtool.compress import meshbuilder_rollout
    k = 2 * meshbuilder.GREEDY_MAX_VALENCE
    f = np.stack([np.zeros(k, int), np.ones(k, int), np.arange(2, k + 2)], 1)
    f[1::2] = f[1::2][:, [1, 0, 2]]
    f = np.ascontiguousarray(f, dtype=np.int32)
    assert meshbuilder._has_crowded_edge(f, k + 2) and not meshbuilder._has_crowded_edge(tray()[1], 2216)
    monkeypatch.setattr(meshbuilder_rollout, "rollout_walk", None)     # would fail if called
    vertex, code = build_mesh(f, k + 2, np.random.default_rng(0).random((k + 2, 3)))[:2]
    assert oriented(triangles_of(vertex, code)) == oriented(f)


@pytest.mark.java3d
def test_rolled_out_stream_decodes_in_java3d(java3d, tmp_path):
    """Java 3D decodes the tray's stream (the rollout walk's) to the same oriented triangles
    as hwtool (the live check's comparisons)."""
    from hwtool.compress import encoder
    from test_java3d_live import cross_check
    v, f = tray()
    walk = build_mesh(f, len(v), v)
    encoder.forget_walks()
    em = cross_check(java3d, tmp_path, "tray", v, f, normals=trimesh.Trimesh(v, f, process=False).vertex_normals)
    assert em.stats["vertex_commands"] == int((~walk[2]).sum())
