"""The generalized mesh builder: every triangle once, right orientation, valid buffer use."""

from __future__ import annotations

import numpy as np
import trimesh
from hypothesis import given, settings, strategies as st

from hwtool.compress.meshbuilder import build_mesh, drop_degenerate, triangles_of
from hwtool.compress.meshbuilder_buffer import BUFFER_SIZE, sequence_buffer


def canonical(tris):
    return sorted(min(tuple(t[r:] + t[:r]) for r in range(3)) for t in np.asarray(tris).tolist())


def check(tris, n):
    tris, _ = drop_degenerate(np.asarray(tris).reshape(-1, 3))
    vertex, code, is_ref, ref_index, push = build_mesh(tris, n)
    assert canonical(triangles_of(vertex, code)) == canonical(tris)
    # simulate the mesh buffer: a reference names exactly the vertex it stands for
    ring = []
    for v, r, i, p in zip(vertex.tolist(), is_ref.tolist(), ref_index.tolist(), push.tolist()):
        if r:
            assert 0 <= i < BUFFER_SIZE and i < len(ring) and ring[-1 - i] == v
        elif p:
            ring.append(v)
    # a vertex is pushed only when a later reference uses that push
    pushed_then_used = 0
    last_push = {}
    for k, (v, r, p) in enumerate(zip(vertex.tolist(), is_ref.tolist(), push.tolist())):
        if r:
            pushed_then_used += last_push.pop(v, None) is not None
        elif p:
            assert v not in last_push
            last_push[v] = k
    assert not last_push and pushed_then_used == int(push.sum())
    return vertex, code, is_ref


def test_closed_sphere_sends_each_vertex_about_once():
    m = trimesh.creation.icosphere(5)
    vertex, code, is_ref = check(m.faces, len(m.vertices))
    sent = int((~is_ref).sum())
    # row walk 0.555; the greedy walk it replaced sent 0.594 (Java 3D: about 1.0; the floor is 0.5)
    assert sent / len(m.faces) < 0.57
    assert sent >= len(m.vertices)


def test_scanned_mesh_vertex_commands(fixtures_dir):
    mesh = trimesh.load(fixtures_dir / "meshes" / "bun_zipper.ply", process=False)
    mesh.merge_vertices()
    vertex, code, is_ref = check(mesh.faces, len(mesh.vertices))
    # row walk 0.564 with each row's cap chosen by its estimated bits (0.573 with one cap
    # of 14, 0.590 before leftovers and the step rule); the greedy walk sent 0.661
    assert (~is_ref).sum() / len(mesh.faces) < 0.567


def test_restarts_begin_with_a_buffered_vertex(fixtures_dir):
    """A restart puts a buffered corner first where it has one, so a sent corner is coded
    relative to its neighbour, not to where the last strip ended: on bunny 39 % of the
    restarts began with a sent vertex before (a far position delta each), now almost none."""
    mesh = trimesh.load(fixtures_dir / "meshes" / "bun_zipper.ply", process=False)
    mesh.merge_vertices()
    vertex, code, is_ref = check(mesh.faces, len(mesh.vertices))
    restarts = code <= 1
    assert (restarts & ~is_ref).sum() < 0.02 * restarts.sum()


def test_cad_mesh_leftovers_and_step_rule(fixtures_dir):
    """Triangles whose corners are all still buffered when the row scan passes them are
    emitted then, inside the strip, not left for a later band that re-sends them, and the
    strip moves on along P rather than send when both steps are open: fandisk 0.571 vertex
    commands per triangle (0.592 without either; 0.566 with each row's cap chosen by its
    estimated bits)."""
    mesh = trimesh.load(fixtures_dir / "meshes" / "fandisk.obj", process=False)
    mesh.merge_vertices()
    vertex, code, is_ref = check(mesh.faces, len(mesh.vertices))
    assert (~is_ref).sum() / len(mesh.faces) < 0.57


def test_grid_open_boundary():
    w = 30
    tris = [(j * w + i, j * w + i + 1, (j + 1) * w + i + 1) for j in range(w - 1) for i in range(w - 1)]
    tris += [(j * w + i, (j + 1) * w + i + 1, (j + 1) * w + i) for j in range(w - 1) for i in range(w - 1)]
    check(tris, w * w)


def test_fan_and_strip_codes_both_used():
    m = trimesh.creation.icosphere(3)
    _, code, _ = check(m.faces, len(m.vertices))
    assert {2, 3} <= set(code.tolist())


def test_pathological_cases():
    check([(0, 1, 2)], 3)                                        # one triangle
    check([(0, 1, 2), (0, 1, 2), (2, 1, 0)], 3)                  # duplicate and flipped copy
    check([(0, 1, 2), (1, 0, 3), (0, 1, 4), (4, 1, 5)], 6)       # non-manifold edge 0-1
    check([(0, 1, 2), (3, 4, 5), (6, 7, 8)], 9)                  # disconnected triangles
    check([(0, 0, 1), (1, 2, 3)], 4)                             # a degenerate one is dropped
    check(np.zeros((0, 3), int), 0)


def test_drop_degenerate_counts():
    kept, dropped = drop_degenerate(np.array([(0, 0, 1), (1, 2, 2), (3, 1, 3), (0, 1, 2)]))
    assert dropped == 3 and kept.tolist() == [[0, 1, 2]]


@given(st.lists(st.tuples(st.integers(0, 11), st.integers(0, 11), st.integers(0, 11)),
                min_size=1, max_size=120))
@settings(max_examples=150, deadline=None)
def test_random_triangle_soups(tris):
    check(tris, 12)


def test_sequence_buffer_for_points():
    once = list(range(6, 30))                      # sent once: never pushed, 0 stays buffered
    seq = np.array([0, 1, 2, 0, 5, 1, 0] + once + [0])
    is_ref, idx, push = sequence_buffer(seq, 40)
    assert is_ref.tolist()[:7] == [False, False, False, True, False, True, True]
    assert is_ref[-1] and not push[7:-1].any()
    twice = list(range(6, 30)) * 2                 # 24 pushes in between evict 0: sent again
    is_ref, idx, push = sequence_buffer(np.array([0, 0] + twice + [0]), 40)
    assert is_ref[1] and not is_ref[-1]


def test_push_only_when_next_use_is_within_reach():
    from hwtool.compress.meshbuilder_buffer import PUSH_REACH
    m = trimesh.creation.icosphere(4)
    vertex, code, is_ref, ref_index, push = build_mesh(np.asarray(m.faces), len(m.vertices),
                                                       np.asarray(m.vertices))
    nxt = {}
    far_pushes = 0
    for i in range(len(vertex) - 1, -1, -1):
        j = nxt.get(int(vertex[i]))
        if push[i]:
            assert j is not None and is_ref[j]
            far_pushes += j - i > PUSH_REACH
        nxt[int(vertex[i])] = i
    assert far_pushes == 0 and push.sum() > 0


def test_hostile_meshes_every_triangle_once():
    check([(0, 1, 2)] * 2000, 3)                                         # one triangle 2,000 times
    check([(0, 1, 2), (2, 1, 0)] * 500, 3)                               # and flipped copies
    check([(0, 1, k) for k in range(2, 300)], 300)                       # 298 triangles on one edge
    check([(0, k, k + 1) for k in range(1, 20000)], 20001)               # a 20,000-corner fan
    check(np.arange(3 * 500).reshape(-1, 3), 3 * 500)                    # isolated triangles
    k = 60                                                               # a Moebius strip
    mobius = []
    for i in range(k):
        a, b = 2 * i, 2 * i + 1
        c, d = (2 * i + 2, 2 * i + 3) if i < k - 1 else (1, 0)
        mobius += [(a, b, c), (b, d, c)]
    check(mobius, 2 * k)
    parts = [trimesh.creation.icosphere(2), trimesh.creation.box(), trimesh.creation.annulus(1, 2, 1)]
    tris, offset = [], 0                                                 # several components
    for m in parts:
        tris.append(np.asarray(m.faces) + offset)
        offset += len(m.vertices)
    check(np.concatenate(tris), offset)


def test_high_valence_stays_linear():
    """A 200,000-corner fan and a triangle repeated 20,000 times (the robustness
    sweep's former hangs: the greedy walk was cubic in the valence) come out whole."""
    n = 200_000
    fan = np.array([(0, i, i + 1) for i in range(1, n)], np.int32)
    vertex, code, is_ref, _, _ = build_mesh(fan, n + 1)
    assert len(triangles_of(vertex, code)) == len(fan)
    assert (~is_ref).sum() <= 1.02 * len(fan)           # a fan sends each rim vertex once
    same = np.array([(0, 1, 2)] * 20_000, np.int32)
    vertex, code, is_ref, _, _ = build_mesh(same, 3)
    assert canonical(triangles_of(vertex, code)) == canonical(same)


def test_greedy_walk_kept_where_it_wins():
    """A cylinder's caps are fans with few BFS levels: the row walk alone sends
    0.68 vertices per triangle, the greedy walk 0.55, and build_mesh keeps the latter."""
    from hwtool.compress.meshbuilder import _row_walk
    from hwtool.compress.meshbuilder_buffer import assign_buffer
    m = trimesh.creation.cylinder(radius=1, height=5, sections=64)
    tris = np.ascontiguousarray(m.faces, dtype=np.int32)
    v, c = _row_walk(tris, np.int64(len(m.vertices)), np.int64(14))
    band_sent = int((~assign_buffer(v, np.int32(len(m.vertices)))[0]).sum())
    _, _, is_ref = check(tris, len(m.vertices))
    assert int((~is_ref).sum()) < band_sent
