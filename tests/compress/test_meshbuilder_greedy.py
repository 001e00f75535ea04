"""The greedy walk's fans around hubs (meshbuilder_greedy.greedy_walk's fan_valence)."""

from __future__ import annotations

import numpy as np

from hwtool.compress.meshbuilder import triangles_of
from hwtool.compress.meshbuilder_buffer import assign_buffer
from hwtool.compress.meshbuilder_greedy import greedy_walk


def oriented(tris):
    """Each triangle as its rotation starting at its lowest index (orientation kept)."""
    return sorted(min(tuple(t[r:] + t[:r]) for r in range(3)) for t in np.asarray(tris).tolist())


def hub_disk(k, rings):
    """A fan of k triangles around vertex 0, then rings-1 annuli of 2k triangles each."""
    tris = [(0, 1 + i, 1 + (i + 1) % k) for i in range(k)]
    for r in range(rings - 1):
        a, b = 1 + r * k, 1 + (r + 1) * k
        for i in range(k):
            j = (i + 1) % k
            tris += [(a + i, b + i, b + j), (a + i, b + j, a + j)]
    return np.array(tris, np.int32), 1 + rings * k


def sends(tris, n, fan_valence):
    order = np.arange(len(tris), dtype=np.int32)
    vertex, code = greedy_walk(tris, np.int32(n), order, np.int64(13), np.int64(fan_valence))
    assert oriented(triangles_of(vertex, code)) == oriented(tris)
    return int((~assign_buffer(vertex, np.int32(n))[0]).sum())


def test_hub_fans_exempt_from_row_ends():
    """Triangles in shuffled order: the walk enters the 40-triangle hub's fan mid-row; with the
    exemption it finishes the fan (its centre stays in the window) instead of leaving the
    rest for a strip that re-sends the hub."""
    tris, n = hub_disk(40, 6)
    shuffled = tris[np.random.default_rng(1).permutation(len(tris))]
    assert sends(shuffled, n, 10) < sends(shuffled, n, 1 << 30)
    # no vertex of at least fan_valence triangles: the same walk
    plain, n = hub_disk(8, 6)
    assert sends(plain, n, 10) == sends(plain, n, 1 << 30)
