"""Mesh connectivity for the mesh builders (spec 12.3; `meshbuilder`): per-vertex
triangle lists, the triangle across each edge, breadth-first levels.

All linear in the triangle count for any valence: the walks that use them are.
"""

from __future__ import annotations

import numpy as np

from .aot import njit

# Edge adjacency scans incidence lists while that costs at most this many triangles per edge.
SCAN_LIMIT = 16


@njit(cache=True, nogil=True)
def _incidence(tris, n, order):
    """CSR lists of the triangles around each vertex, each list in `order`."""
    count = np.zeros(n + 1, np.int64)
    for t in range(tris.shape[0]):
        for k in range(3):
            count[tris[t, k] + 1] += 1
    for v in range(n):
        count[v + 1] += count[v]
    fill = count[:-1].copy()
    lst = np.empty(3 * tris.shape[0], np.int64)
    for i in range(order.shape[0]):
        t = order[i]
        for k in range(3):
            v = tris[t, k]
            lst[fill[v]] = t
            fill[v] += 1
    return count, lst


@njit(cache=True, nogil=True)
def _counting_order(key, nkeys, order_in):
    """Stable counting sort of the items `order_in` by `key[item]` (0 <= key < nkeys)."""
    count = np.zeros(nkeys + 1, np.int64)
    for i in range(order_in.shape[0]):
        count[key[order_in[i]] + 1] += 1
    for k in range(nkeys):
        count[k + 1] += count[k]
    out = np.empty_like(order_in)
    for i in range(order_in.shape[0]):
        it = order_in[i]
        k = key[it]
        out[count[k]] = it
        count[k] += 1
    return out


@njit(cache=True, nogil=True)
def _edge_adjacency(tris, n, off, lst):
    """Triangle across each edge: its index, -1 for a border edge, -2 when more than two share it.

    Each edge looks through the triangles of its endpoint with fewer of them; when
    that adds up to more than SCAN_LIMIT per edge (thousands of copies of one
    triangle), the 3T edges are radix-sorted by (low, high) vertex instead, so
    either way the cost is linear.
    """
    T = tris.shape[0]
    work = 0
    for t in range(T):
        for k in range(3):
            a = tris[t, k]
            b = tris[t, (k + 1) % 3]
            work += min(off[a + 1] - off[a], off[b + 1] - off[b])
    if work > SCAN_LIMIT * 3 * T:
        return _edge_adjacency_sorted(tris, n)
    adj = np.full((T, 3), -3, np.int32)
    for t in range(T):
        for k in range(3):
            if adj[t, k] != -3:
                continue
            a = tris[t, k]
            b = tris[t, (k + 1) % 3]
            u, w = (a, b) if off[a + 1] - off[a] <= off[b + 1] - off[b] else (b, a)
            found = -1
            for j in range(off[u], off[u + 1]):
                s = lst[j]
                if s != t and (tris[s, 0] == w or tris[s, 1] == w or tris[s, 2] == w):
                    found = s if found == -1 else -2
            adj[t, k] = found
            if found >= 0:
                adj[found, _edge_slot(tris, found, a, b)] = t
            elif found == -2:
                for j in range(off[u], off[u + 1]):
                    s = lst[j]
                    if s != t and (tris[s, 0] == w or tris[s, 1] == w or tris[s, 2] == w):
                        adj[s, _edge_slot(tris, s, a, b)] = -2
    return adj


@njit(cache=True, nogil=True)
def _edge_adjacency_sorted(tris, n):
    """`_edge_adjacency` by sorting the edges: two counting sorts, linear for any valence."""
    T = tris.shape[0]
    lo = np.empty(3 * T, np.int64)
    hi = np.empty(3 * T, np.int64)
    for t in range(T):
        for k in range(3):
            a = tris[t, k]
            b = tris[t, (k + 1) % 3]
            lo[3 * t + k] = min(a, b)
            hi[3 * t + k] = max(a, b)
    order = _counting_order(hi, n, np.arange(3 * T))
    order = _counting_order(lo, n, order)
    adj = np.full((T, 3), -1, np.int32)
    i = 0
    while i < 3 * T:
        j = i + 1
        while j < 3 * T and lo[order[j]] == lo[order[i]] and hi[order[j]] == hi[order[i]]:
            j += 1
        if j - i == 2:
            e, f = order[i], order[i + 1]
            adj[e // 3, e % 3] = f // 3
            adj[f // 3, f % 3] = e // 3
        elif j - i > 2:
            for q in range(i, j):
                e = order[q]
                adj[e // 3, e % 3] = -2
        i = j
    return adj


@njit(cache=True, nogil=True)
def _bfs(tris, off, lst, source, level, stamp, mark, queue):
    """Breadth-first levels from `source` over the vertices joined by triangles.

    Fills `queue` with the vertices reached, in level order; returns how many.
    """
    stamp[source] = mark
    level[source] = 0
    queue[0] = source
    head = 0
    tail = 1
    while head < tail:
        v = queue[head]
        head += 1
        for j in range(off[v], off[v + 1]):
            t = lst[j]
            for k in range(3):
                w = tris[t, k]
                if stamp[w] != mark:
                    stamp[w] = mark
                    level[w] = level[v] + 1
                    queue[tail] = w
                    tail += 1
    return tail


@njit(cache=True, nogil=True)
def _levels(tris, n, off, lst):
    """Per vertex its BFS level, per triangle its key (component base + lowest level).

    Per connected component: BFS from its first vertex, then again from the last
    vertex that reached (a peripheral vertex); components get disjoint key ranges, in
    the order of their first vertex.  Returns (level, key, number of keys).
    """
    T = tris.shape[0]
    level = np.zeros(n, np.int64)
    stamp = np.zeros(n, np.int64)
    comp_base = np.zeros(n, np.int64)
    queue = np.empty(n, np.int64)
    base = 0
    mark = 0
    for v in range(n):
        if stamp[v] != 0 or off[v + 1] == off[v]:
            continue
        mark += 1
        count = _bfs(tris, off, lst, v, level, stamp, mark, queue)
        mark += 1
        count = _bfs(tris, off, lst, queue[count - 1], level, stamp, mark, queue)
        for i in range(count):
            comp_base[queue[i]] = base
        base += level[queue[count - 1]] + 1
    key = np.empty(T, np.int64)
    for t in range(T):
        key[t] = comp_base[tris[t, 0]] + min(level[tris[t, 0]], level[tris[t, 1]], level[tris[t, 2]])
    return level, key, base


@njit(cache=True, nogil=True)
def _edge_slot(tris, t, a, b):
    for k in range(3):
        e0 = tris[t, k]
        e1 = tris[t, (k + 1) % 3]
        if (e0 == a and e1 == b) or (e0 == b and e1 == a):
            return k
    return -1
