"""Reuse of generalized meshes across encodes of the same triangles (animation frames).

A baked animation encodes the same triangles hundreds of times with new positions,
and `build_mesh` (spec 12.3-12.4) is much of each encode.  The output must not
depend on what was encoded before (CONTRACT: deterministic), so a walk is reused
only when everything it depends on is equal: the triangles, the vertex count and
what `build_mesh` takes from the positions.  That is only the start order of its
greedy walk (triangles by their lowest coordinate along the longest axis of the
bounding box, ties by index), which the greedy walk consults only when it has
drawn every triangle of the vertex-connected components it entered, to start the
first component left at its first triangle in that order.  So the walk depends on
the positions only through the axis and each component's start triangle, in start
order (`component_starts`), which a deforming frame usually keeps.  (The band walk
does not use positions at all; which walk wins is decided inside `build_mesh`, so
the key stays this conservative.)  tests/compress/test_walk_cache.py checks cached
against uncached bytes, and equal starts giving equal walks, against the builder.

A triangle set seen once costs only copies (no hashing, no component labels):
the work starts when it comes again.  Returned arrays are shared with the cache
(the encoder only reads them).
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np

from .aot import entry, njit
from .meshbuilder import build_mesh


class WalkCache:
    """`build` = `build_mesh(tris, n_vertices, qpos)`, from the cache when it holds that walk."""

    MAX_OUTPUT = 1 << 22           # output vertices plus triangles held in all (~60 MB)
    MAX_MESHES = 8
    MAX_WALKS = 64                 # per triangle set

    def __init__(self):
        self._meshes: OrderedDict[tuple, dict] = OrderedDict()
        self._held = 0
        self._lock = threading.Lock()

    def build(self, tris: np.ndarray, n_vertices: int, qpos: np.ndarray):
        count = tris.shape[0]
        if count == 0:
            return build_mesh(tris, n_vertices, qpos)
        fingerprint = (count, n_vertices, tris[::max(1, count // 32)].tobytes())
        with self._lock:
            mesh = self._meshes.get(fingerprint)
            if mesh is not None:
                self._meshes.move_to_end(fingerprint)
        if mesh is None or not np.array_equal(mesh["tris"], tris):
            walk = build_mesh(tris, n_vertices, qpos)
            size = count + len(walk[0])       # the triangles' copy and the first walk
            with self._lock:
                old = self._meshes.pop(fingerprint, None)
                self._held -= old["held"] if old is not None else 0
                if size <= self.MAX_OUTPUT:       # larger meshes are not kept at all
                    self._meshes[fingerprint] = {"tris": tris.copy(), "roots": None, "walks": OrderedDict(),
                                                 "first": (qpos.copy(), walk), "held": size}
                    self._held += size
                    self._evict()
            return walk
        with self._lock:
            if mesh["roots"] is None:
                mesh["roots"] = component_roots(tris, np.int32(n_vertices))
                first_qpos, first_walk = mesh.pop("first")     # already counted in "held"
                mesh["walks"][component_starts(tris, mesh["roots"], first_qpos).tobytes()] = first_walk
            key = component_starts(tris, mesh["roots"], qpos).tobytes()
            walk = mesh["walks"].get(key)
            if walk is not None:
                mesh["walks"].move_to_end(key)
                return walk
        walk = build_mesh(tris, n_vertices, qpos)
        with self._lock:
            self._add(mesh, key, walk)
            self._evict()
        return walk

    def _add(self, mesh, key, walk):
        if key in mesh["walks"]:
            return
        mesh["walks"][key] = walk
        mesh["held"] += len(walk[0])
        self._held += len(walk[0])
        while len(mesh["walks"]) > self.MAX_WALKS:
            _, old = mesh["walks"].popitem(last=False)
            mesh["held"] -= len(old[0])
            self._held -= len(old[0])

    def _evict(self):
        while len(self._meshes) > self.MAX_MESHES or (self._held > self.MAX_OUTPUT and len(self._meshes) > 1):
            _, old = self._meshes.popitem(last=False)
            self._held -= old["held"]
        newest = next(reversed(self._meshes.values()), None)
        while newest is not None and self._held > self.MAX_OUTPUT and newest["walks"]:
            _, old = newest["walks"].popitem(last=False)
            newest["held"] -= len(old[0])
            self._held -= len(old[0])


@entry
@njit(cache=True, nogil=True)
def component_roots(tris, n):
    """Per triangle, a label of its vertex-connected component (union-find root)."""
    parent = np.arange(n)
    for t in range(tris.shape[0]):
        for k in range(2):
            a = tris[t, k]
            b = tris[t, k + 1]
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            while parent[b] != b:
                parent[b] = parent[parent[b]]
                b = parent[b]
            if a != b:
                parent[max(a, b)] = min(a, b)
    roots = np.empty(tris.shape[0], np.int64)
    for t in range(tris.shape[0]):
        a = tris[t, 0]
        while parent[a] != a:
            a = parent[a]
        roots[t] = a
    return roots


@entry
@njit(cache=True, nogil=True)
def component_starts(tris, roots, qpos):
    """[longest axis, then each component's first triangle in `build_mesh`'s start order
    (lowest coordinate along that axis, ties by index), components in that order]."""
    lo = qpos[0].copy()
    hi = qpos[0].copy()
    for i in range(qpos.shape[0]):
        for c in range(3):
            lo[c] = min(lo[c], qpos[i, c])
            hi[c] = max(hi[c], qpos[i, c])
    axis = 0
    for c in range(1, 3):
        if hi[c] - lo[c] > hi[axis] - lo[axis]:
            axis = c
    T = tris.shape[0]
    key = np.empty(T, np.int64)
    first = np.full(qpos.shape[0], -1, np.int64)
    for t in range(T):
        key[t] = min(qpos[tris[t, 0], axis], qpos[tris[t, 1], axis], qpos[tris[t, 2], axis])
        r = roots[t]
        if first[r] < 0 or key[t] < key[first[r]]:
            first[r] = t
    count = 0
    for r in range(first.shape[0]):
        if first[r] >= 0:
            count += 1
    starts = np.empty(count + 1, np.int64)
    starts[0] = axis
    sort_key = np.empty(count, np.int64)
    count = 0
    for r in range(first.shape[0]):
        if first[r] >= 0:
            starts[count + 1] = first[r]
            sort_key[count] = key[first[r]] * (T + 1) + first[r]
            count += 1
    starts[1:] = starts[1:][np.argsort(sort_key)]
    return starts
