"""The generalized mesh builder: every triangle once, right orientation, valid buffer use."""

from __future__ import annotations

import numpy as np
import trimesh
from hypothesis import given, settings, strategies as st

from hwtool.compress.meshbuilder import (BUFFER_SIZE, build_mesh, drop_degenerate,
                                         sequence_buffer, triangles_of)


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
    m = trimesh.creation.icosphere(4)
    vertex, code, is_ref = check(m.faces, len(m.vertices))
    sent = int((~is_ref).sum())
    assert sent / len(m.faces) < 0.7          # Java 3D: about 1.0; the floor is 0.5
    assert sent >= len(m.vertices)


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
    from hwtool.compress.meshbuilder import PUSH_REACH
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
