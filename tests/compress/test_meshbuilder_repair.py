"""The repair pass (`meshbuilder_repair.repair`): the same triangles in their own
orientation, valid buffer references, never more vertices sent."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hwtool.compress.meshbuilder import _greedy_order, _row_walk, build_mesh, triangles_of
from hwtool.compress.meshbuilder_buffer import BUFFER_SIZE, assign_buffer
from hwtool.compress.meshbuilder_greedy import greedy_walk
from hwtool.compress.meshbuilder_repair import repair


def oriented(tris):
    """Each triangle as its rotation starting at its lowest index (orientation kept)."""
    return sorted(min(tuple(t[r:] + t[:r]) for r in range(3)) for t in np.asarray(tris).tolist())


def references_valid(vertex, is_ref, ref_index, push):
    ring = []
    for v, r, i, p in zip(vertex.tolist(), is_ref.tolist(), ref_index.tolist(), push.tolist()):
        if r:
            if not (0 <= i < BUFFER_SIZE and i < len(ring) and ring[-1 - i] == v):
                return False
        elif p:
            ring.append(v)
    return True


def walks():
    ico = trimesh.creation.icosphere(3)
    tris = np.ascontiguousarray(ico.faces, dtype=np.int32)
    n = len(ico.vertices)
    yield tris, n, greedy_walk(tris, np.int32(n), _greedy_order(tris, ico.vertices, n), np.int64(13),
                               np.int64(10))
    torus = trimesh.creation.torus(1, 0.3)
    t2 = np.ascontiguousarray(torus.faces, dtype=np.int32)
    yield t2, len(torus.vertices), _row_walk(t2, np.int64(len(torus.vertices)), np.int64(14))
    # two components, a duplicate and a flipped copy: strips end at each
    extra = np.array([t2[0], t2[0], t2[5][::-1]], np.int32)
    t3 = np.concatenate([tris, t2 + n, extra + n])
    n3 = n + len(torus.vertices)
    yield t3, n3, _row_walk(t3, np.int64(n3), np.int64(14))


@pytest.mark.parametrize("case", range(3))
def test_repair_keeps_triangles_and_buffer(case):
    tris, n, (vertex, code) = list(walks())[case]
    is_ref, ref_index, push = assign_buffer(vertex, np.int32(n))
    v2, c2, r2, i2, p2 = repair(vertex, code, n, is_ref, ref_index, push)
    assert oriented(triangles_of(v2, c2)) == oriented(triangles_of(vertex, code)) == oriented(tris)
    assert references_valid(v2, r2, i2, p2)
    assert (~r2).sum() <= (~is_ref).sum()
    # the buffer use is pass 2's for the new sequence
    for a, b in zip((r2, i2, p2), assign_buffer(v2, np.int32(n))):
        assert np.array_equal(a, b)


def test_repair_saves_a_send():
    """On the greedy walk of icosphere(3) some re-sent vertex's triangles fit where their
    corners were all buffered: moved there as references, one send fewer."""
    tris, n, (vertex, code) = next(walks())
    is_ref, ref_index, push = assign_buffer(vertex, np.int32(n))
    r2 = repair(vertex, code, n, is_ref, ref_index, push)[2]
    assert (~r2).sum() < (~is_ref).sum()


def test_build_mesh_repairs_small_irregular_meshes(monkeypatch):
    """build_mesh runs the pass on its chosen walk (icosphere(3)'s walk sends 0.57 per
    triangle, above MIRROR_TRY): no more sends than without it, the same triangles."""
    from hwtool.compress import meshbuilder
    ico = trimesh.creation.icosphere(3)
    tris = np.ascontiguousarray(ico.faces, dtype=np.int32)
    vertex, code, is_ref, _, _ = build_mesh(tris, len(ico.vertices), ico.vertices)
    assert oriented(triangles_of(vertex, code)) == oriented(tris)
    monkeypatch.setattr(meshbuilder, "REPAIR_MAX_TRIANGLES", 0)
    unrepaired = build_mesh(tris, len(ico.vertices), ico.vertices)[2]
    assert (~is_ref).sum() <= (~unrepaired).sum()


@pytest.mark.java3d
def test_repaired_stream_decodes_in_java3d(java3d, tmp_path, monkeypatch):
    """A decimated sphere whose walk the pass changes: Java 3D decodes the moved strips of
    references to the same oriented triangles as hwtool (the live check's comparisons)."""
    import fast_simplification

    from hwtool.compress import encoder, meshbuilder
    from test_java3d_live import cross_check
    ico = trimesh.creation.icosphere(5)
    v, f = fast_simplification.simplify(ico.vertices, ico.faces, 0.9)
    f = np.ascontiguousarray(f, dtype=np.int32)
    repaired = build_mesh(f, len(v), v)
    monkeypatch.setattr(meshbuilder, "REPAIR_MAX_TRIANGLES", 0)
    assert (~repaired[2]).sum() < (~build_mesh(f, len(v), v)[2]).sum()
    monkeypatch.undo()
    encoder.forget_walks()
    em = cross_check(java3d, tmp_path, "decimated", v, f, normals=trimesh.Trimesh(v, f).vertex_normals)
    assert em.stats["vertex_commands"] == int((~repaired[2]).sum())
