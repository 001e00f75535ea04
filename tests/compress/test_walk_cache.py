"""The encoder's walk cache: frames of one animation reuse the generalized mesh, and the
bytes never depend on what was encoded before (CONTRACT: deterministic output)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import hwtool.compress.encoder as encoder
import hwtool.compress.walk_cache as walk_cache
from hwtool.compress.decoder import decode
from hwtool.compress.meshbuilder import build_mesh, drop_degenerate
from hwtool.compress.quantize import EncodeError, quantize_positions


def scene_mesh():
    """Three components of different shapes and sizes (the walk restarts between them)."""
    a = trimesh.creation.icosphere(2)
    b = trimesh.creation.box()
    c = trimesh.creation.cylinder(radius=0.3, height=2.0, sections=12)
    parts, faces, offset = [], [], 0
    for mesh, shift in ((a, (0, 0, 0)), (b, (3, 0, 0)), (c, (0, 3, 1))):
        parts.append(np.asarray(mesh.vertices) + shift)
        faces.append(np.asarray(mesh.faces) + offset)
        offset += len(mesh.vertices)
    return np.concatenate(parts), np.concatenate(faces)


def frames(pos, count=12):
    """A deforming animation: waves, a stretch that changes the longest axis, jitter."""
    rng = np.random.default_rng(4)
    out = []
    for k in range(count):
        p = pos.copy()
        p[:, 1] += 0.2 * np.sin(2.0 * p[:, 0] + 0.7 * k)
        p[:, 2] *= 1.0 + 0.4 * k                     # from frame ~5 on, z is the longest axis
        p += rng.normal(scale=0.002 * (k % 3), size=p.shape)
        out.append(p)
    return out


def normals_of(p, f):
    return np.asarray(trimesh.Trimesh(p, f, process=False).vertex_normals)


def fresh_encode(monkeypatch, p, f, **kw):
    monkeypatch.setattr(encoder, "_WALKS", encoder._WALKS)     # restored after the test
    encoder.forget_walks()
    return encoder.encode_mesh(p, f, **kw).geometry.data


def test_cached_frames_give_the_bytes_of_uncached_encodes(monkeypatch):
    pos, faces = scene_mesh()
    anim = frames(pos)
    alone = [fresh_encode(monkeypatch, p, faces, normals=normals_of(p, faces)) for p in anim]
    monkeypatch.setattr(encoder, "_WALKS", walk_cache.WalkCache())
    calls = []
    real = walk_cache.build_mesh
    monkeypatch.setattr(walk_cache, "build_mesh", lambda *a: calls.append(len(a[0])) or real(*a))
    for order in (range(len(anim)), reversed(range(len(anim)))):
        for i in order:
            p = anim[i]
            assert encoder.encode_mesh(p, faces, normals=normals_of(p, faces)).geometry.data == alone[i]
    assert len(calls) < len(anim)          # the walk was reused


def test_walk_depends_on_positions_only_through_the_component_starts():
    """What the cache key assumes of build_mesh: equal starts, equal walk (the frames
    have several different starts, so the check is not vacuous)."""
    pos, faces = scene_mesh()
    tris, _ = drop_degenerate(faces)
    roots = walk_cache.component_roots(tris, np.int32(len(pos)))
    walks = {}
    for p in frames(pos, 16):
        q, _, _ = quantize_positions(p, 16)
        key = walk_cache.component_starts(tris, roots, q).tobytes()
        walk = build_mesh(tris, len(pos), q)
        if key in walks:
            for a, b in zip(walks[key], walk):
                np.testing.assert_array_equal(a, b)
        walks[key] = walk
    assert len(walks) >= 2


def test_same_fingerprint_other_triangles_do_not_share_a_walk(monkeypatch):
    pos, faces = scene_mesh()
    other = faces.copy()
    step = max(1, len(faces) // 32)
    i, j = 1, 2 if step > 2 else 1                  # rows the fingerprint does not sample
    assert i % step and j % step
    other[[i, j]] = other[[j, i]]
    other[i] = other[i][::-1]                      # and one triangle turned around
    want = fresh_encode(monkeypatch, pos, other)
    monkeypatch.setattr(encoder, "_WALKS", walk_cache.WalkCache())
    encoder.encode_mesh(pos, faces)
    encoder.encode_mesh(pos, faces)
    assert encoder.encode_mesh(pos, other).geometry.data == want


def test_changing_the_callers_array_afterwards_does_not_poison_the_cache(monkeypatch):
    pos, faces = scene_mesh()
    mine = faces.astype(np.int32)
    monkeypatch.setattr(encoder, "_WALKS", walk_cache.WalkCache())
    encoder.encode_mesh(pos, mine)
    original = mine.copy()
    mine[:, [1, 2]] = mine[:, [2, 1]]              # flipped in place by the caller
    flipped = encoder.encode_mesh(pos, mine).geometry.data
    assert flipped == fresh_encode(monkeypatch, pos, mine.copy())
    assert encoder.encode_mesh(pos, original).geometry.data == fresh_encode(monkeypatch, pos, original)


@pytest.mark.parametrize("limit", [1, 3])
def test_eviction_keeps_results_exact(monkeypatch, limit):
    pos, faces = scene_mesh()
    cache = walk_cache.WalkCache()
    cache.MAX_WALKS = limit
    cache.MAX_OUTPUT = 4 * len(faces)               # the first walk and about three more
    anim = frames(pos, 6)
    alone = [fresh_encode(monkeypatch, p, faces) for p in anim]
    monkeypatch.setattr(encoder, "_WALKS", cache)
    for _ in range(2):
        for p, want in zip(anim, alone):
            assert encoder.encode_mesh(p, faces).geometry.data == want
    assert all(len(m["walks"]) <= limit for m in cache._meshes.values())
    assert cache._held == sum(m["held"] for m in cache._meshes.values())


def test_memory_stays_bounded(monkeypatch):
    pos, faces = scene_mesh()
    cache = walk_cache.WalkCache()
    cache.MAX_OUTPUT = 3 * len(faces)
    monkeypatch.setattr(encoder, "_WALKS", cache)
    for p in frames(pos, 8):
        encoder.encode_mesh(p, faces)
        assert cache._held <= cache.MAX_OUTPUT
        assert cache._held == sum(m["held"] for m in cache._meshes.values())
    monkeypatch.setattr(encoder, "_WALKS", walk_cache.WalkCache())   # a mesh larger than the budget
    encoder._WALKS.MAX_OUTPUT = len(faces)
    encoder.encode_mesh(pos, faces)
    assert not encoder._WALKS._meshes and encoder._WALKS._held == 0


def test_frames_given_one_walk_pose_build_once(monkeypatch):
    pos, faces = scene_mesh()
    anim = frames(pos)
    alone = [fresh_encode(monkeypatch, p, faces, walk_positions=pos) for p in anim]
    encoder.forget_walks()
    calls = []
    real = walk_cache.build_mesh
    monkeypatch.setattr(walk_cache, "build_mesh", lambda *a: calls.append(1) or real(*a))
    got = [encoder.encode_mesh(p, faces, walk_positions=pos).geometry.data for p in anim]
    assert got == alone and len(calls) == 1
    # the default is the frame's own positions
    assert encoder.encode_mesh(anim[3], faces, walk_positions=anim[3]).geometry.data == \
        fresh_encode(monkeypatch, anim[3], faces)
    decoded = decode(encoder.encode_mesh(anim[5], faces, walk_positions=pos).geometry)
    assert len(decoded.triangles) == len(faces)


def test_walk_positions_must_match_the_vertices():
    pos, faces = scene_mesh()
    with pytest.raises(EncodeError) as info:
        encoder.encode_mesh(pos, faces, walk_positions=pos[:-1])
    assert info.value.code == "HW-E-ENCODE-SHAPE"
