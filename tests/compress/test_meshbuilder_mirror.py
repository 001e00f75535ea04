"""The row walk's mirror image (`meshbuilder.mirror_walk`): the same triangles, each in its
own orientation, and `build_mesh` keeps it where it is cheaper."""

from __future__ import annotations

import numpy as np
import trimesh

from hwtool.compress.meshbuilder import (MIRROR_MARGIN, MIRROR_TRY, REF_BITS, SEND_BITS, _row_walk,
                                         build_mesh, drop_degenerate, mirror_walk, triangles_of)
from hwtool.compress.meshbuilder_buffer import sequence_buffer


def oriented(tris):
    """Each triangle as its rotation starting at its lowest index (orientation kept)."""
    return sorted(min(tuple(t[r:] + t[:r]) for r in range(3)) for t in np.asarray(tris).tolist())


def estimate(vertex, n):
    is_ref = sequence_buffer(vertex, n)[0]
    return SEND_BITS * int((~is_ref).sum()) + REF_BITS * int(is_ref.sum()), int((~is_ref).sum())


def open_grid(k=9):
    """A square grid with a hole cut out and one triangle turned round (open borders,
    an orientation break)."""
    idx = np.arange(k * k).reshape(k, k)
    tris = []
    for i in range(k - 1):
        for j in range(k - 1):
            if 3 <= i <= 4 and 3 <= j <= 4:
                continue
            a, b, c, d = idx[i, j], idx[i, j + 1], idx[i + 1, j], idx[i + 1, j + 1]
            tris += [(a, b, d), (a, d, c)]
    tris = np.array(tris)
    tris[5] = tris[5][::-1]
    return tris, k * k


def test_mirror_walk_draws_every_triangle_once_in_its_orientation(fixtures_dir):
    mesh = trimesh.load(fixtures_dir / "meshes" / "fandisk.obj", process=False)
    mesh.merge_vertices()
    cases = [(np.asarray(mesh.faces), len(mesh.vertices)), open_grid()]
    for part in (trimesh.creation.box(), trimesh.creation.cylinder(radius=1.0, height=3.0, sections=20)):
        cases.append((np.asarray(part.faces), len(part.vertices)))
    for faces, n in cases:
        tris, _ = drop_degenerate(faces)
        vertex, code = mirror_walk(tris, n)
        assert oriented(triangles_of(vertex, code)) == oriented(tris)


def test_build_mesh_keeps_the_mirror_where_it_is_cheaper(fixtures_dir):
    """fandisk: the mirror image sweeps round the other way and sends fewer vertices
    (0.5621 against 0.5632 per triangle as the benchmark loads it); build_mesh keeps it."""
    mesh = trimesh.load(fixtures_dir / "meshes" / "fandisk.obj", process=False)
    mesh.merge_vertices()
    tris, _ = drop_degenerate(np.asarray(mesh.faces))
    n = len(mesh.vertices)
    plain, _ = _row_walk(tris, np.int64(n), np.int64(14))
    mirrored, _ = mirror_walk(tris, n)
    plain_bits, plain_sends = estimate(plain, n)
    mirror_bits, mirror_sends = estimate(mirrored, n)
    assert plain_sends > MIRROR_TRY * len(tris)          # the mirror is tried here
    assert mirror_bits < MIRROR_MARGIN * plain_bits and mirror_sends < plain_sends
    vertex, code, is_ref, _, _ = build_mesh(tris, n)
    np.testing.assert_array_equal(vertex, mirrored)
    assert oriented(triangles_of(vertex, code)) == oriented(tris)
    assert (~is_ref).sum() / len(tris) < 0.5625


def test_regular_mesh_runs_one_walk():
    """Below MIRROR_TRY (a regular sphere) the mirror is not run: the walk is the row walk's."""
    m = trimesh.creation.icosphere(6)
    tris, _ = drop_degenerate(np.asarray(m.faces))
    plain, plain_code = _row_walk(tris, np.int64(len(m.vertices)), np.int64(14))
    assert estimate(plain, len(m.vertices))[1] <= MIRROR_TRY * len(tris)
    vertex, code, _, _, _ = build_mesh(tris, len(m.vertices))
    np.testing.assert_array_equal(vertex, plain)
    np.testing.assert_array_equal(code, plain_code)
