"""The generalized triangle mesh builder (spec 12.3, 12.4; compressed-geometry.md sections 9-10).

Turns indexed triangles into the vertex sequence of a generalized triangle
mesh: per output vertex a replacement code (0 restart cw, 1 restart ccw,
2 replace middle, 3 replace oldest), whether it is sent (VERTEX) or re-used
from the 16-entry mesh buffer (MESH_BUFFER_REFERENCE, with its index, 0 =
newest push) and whether a sent vertex is pushed.

Why it compresses: a vertex costs ~40-60 bits when sent and 9 bits when
referenced, so the builder walks the mesh in rows ("bands") whose width fits
the buffer (Deering 1995, section 4; Chow 1997; Hoppe 1999 "Optimization of
mesh locality for transparent vertex caching"): a strip runs along the row
just built, re-using its pushed vertices as it goes, and a new row is started
next to the oldest buffered vertex that still has triangles to draw, just
before the next push would evict it.  Strips continue through both strip
steps (code 3) and fan steps (code 2), whichever keeps the front tight; a
restart is taken only when the walk cannot continue or a live vertex is about
to leave the buffer.  Two passes: the walk (with a simulated buffer that
pushes every vertex that still has undrawn triangles), then the exact push and
reference decisions from the known future of every vertex (push only what is
referenced again, drop pushes that never get used).

Handles open and non-manifold meshes, several components, duplicate
triangles and inconsistent orientation (a step is only taken when the strip
reproduces the triangle's own orientation).  Triangles with a repeated index
are dropped by the caller (`drop_degenerate`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

BUFFER_SIZE = 16
"""Mesh buffer entries (spec 12.4)."""


def drop_degenerate(triangles: np.ndarray) -> tuple[np.ndarray, int]:
    """Triangles without a repeated vertex index, and how many were dropped."""
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    keep = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])
    return np.ascontiguousarray(t[keep], dtype=np.int32), int((~keep).sum())


def build_mesh(triangles: np.ndarray, n_vertices: int, positions: np.ndarray | None = None,
               row_limit: int = 13):
    """Generalized mesh of `triangles` (T,3) over `n_vertices` vertices.

    Returns ``(vertex, code, is_ref, ref_index, push)``, one entry per output
    vertex: the vertex index, the replacement code, whether it is a mesh
    buffer reference, the reference index (0 = newest push) and the push bit
    of a sent vertex.  `positions` (optional) chooses where the walk starts
    (at one end of the longest axis), which makes the rows sweep the mesh.
    `row_limit` is the most pushes a row makes before the next row starts
    (measured with PUSH_REACH: 13 sends 0.1-3 % fewer vertices than 12 on 8
    of the 9 benchmark meshes, bunny +0.1 %; 14 is worse everywhere).
    """
    tris = np.ascontiguousarray(triangles, dtype=np.int32).reshape(-1, 3)
    if tris.shape[0] == 0:
        z = np.zeros(0, np.int32)
        return z, z.copy(), np.zeros(0, np.bool_), z.copy(), np.zeros(0, np.bool_)
    if positions is not None and len(positions) == n_vertices:
        p = np.asarray(positions, dtype=np.float64)
        axis = int(np.argmax(p.max(axis=0) - p.min(axis=0)))
        key = p[tris, axis].min(axis=1)
        order = np.argsort(key, kind="stable").astype(np.int32)
    else:
        order = np.arange(tris.shape[0], dtype=np.int32)
    vertex, code = _walk(tris, np.int32(n_vertices), order, np.int64(row_limit))
    is_ref, ref_index, push = _assign_buffer(vertex, np.int32(n_vertices))
    return vertex, code, is_ref, ref_index, push


def sequence_buffer(vertex: np.ndarray, n_vertices: int):
    """Push bits and references for any output sequence (line and point buffers too).

    Returns ``(is_ref, ref_index, push)`` as `build_mesh` does.
    """
    v = np.ascontiguousarray(vertex, dtype=np.int32)
    return _assign_buffer(v, np.int32(n_vertices))


def triangles_of(vertex: np.ndarray, code: np.ndarray) -> np.ndarray:
    """Triangles a generalized strip sequence makes, in decode order (12.12.2).

    The reference semantics of compressed-geometry.md section 10, used to check
    the builder; the decoder has its own implementation.
    """
    out = []
    window: list[int] = []
    ccw = True
    for v, c in zip(vertex.tolist(), code.tolist()):
        if c <= 1 or not window:
            window = [v]
            ccw = c != 0
            continue
        if len(window) < 3:
            window.append(v)
            if len(window) < 3:
                continue
        elif c == 3:
            window = [window[1], window[2], v]
            ccw = not ccw
        else:
            window = [window[0], window[2], v]
        a, b, d = window
        out.append((a, b, d) if ccw else (b, a, d))
    return np.array(out, dtype=np.int32).reshape(-1, 3)


_NEVER = -(1 << 40)
# Tuning (measured on the benchmark meshes, BENCHMARKS.md): a row that runs along an
# earlier one ends after FRESH_RUN consecutive new vertices (it has passed the end of
# the row it follows); the walk's buffer model pushes a vertex that has more than
# IN_WINDOW_SLACK undrawn triangles left (fewer are usually drawn while it is still in
# the strip window); a restart first takes a triangle with at most HOLE_OPEN open
# neighbours whose vertices are buffered; when both a strip and a fan step are possible,
# each is scored with AHEAD_W/10 of the best step after it (AHEAD_DEAD when that is a dead
# end) -- 3-5 % smaller streams on the scanned and CAD meshes for 1.7x the walk time.
FRESH_RUN = 3
IN_WINDOW_SLACK = 1
HOLE_OPEN = 0
AHEAD_W = 3
AHEAD_DEAD = 200
_COST_REF, _COST_NEW, _COST_RESEND = 0, 1, 3
# Pass 2 pushes a vertex only when its next use is at most PUSH_REACH output vertices
# later: a push that waits longer rarely survives 16 newer pushes, and while it waits it
# pushes out vertices needed sooner (measured: 45-70 all save 1-2 % of vertex commands
# on the benchmark meshes against no limit; 35 and 110 save less).
PUSH_REACH = 55


@njit(cache=True, nogil=True)
def _incidence(tris, n):
    """CSR lists of the triangles around each vertex."""
    count = np.zeros(n + 1, np.int64)
    for t in range(tris.shape[0]):
        for k in range(3):
            count[tris[t, k] + 1] += 1
    for v in range(n):
        count[v + 1] += count[v]
    fill = count[:-1].copy()
    lst = np.empty(3 * tris.shape[0], np.int32)
    for t in range(tris.shape[0]):
        for k in range(3):
            v = tris[t, k]
            lst[fill[v]] = t
            fill[v] += 1
    return count, lst


@njit(cache=True, nogil=True)
def _orientation_ok(tris, t, p, q):
    """Whether p -> q is an edge of triangle t in its own (counter-clockwise) order."""
    for k in range(3):
        if tris[t, k] == p:
            return tris[t, (k + 1) % 3] == q
    return False


@njit(cache=True, nogil=True)
def _third(tris, t, a, b):
    for k in range(3):
        v = tris[t, k]
        if v != a and v != b:
            return v
    return -1


@njit(cache=True, nogil=True)
def _vertex_cost(x, sent, pushed_at, npush):
    if pushed_at[x] != _NEVER and npush - 1 - pushed_at[x] < BUFFER_SIZE:
        return _COST_REF
    if not sent[x]:
        return _COST_NEW
    return _COST_RESEND


@njit(cache=True, nogil=True)
def _step_weight(cost):
    """How much the walk dislikes outputting a vertex of this cost.

    A new vertex opens territory, so it ranks below everything else; re-sending an
    expired vertex is wasteful but closes territory the walk left behind (the
    re-send is unavoidable anyway), so it ranks above a new one.  Measured: this
    order saves 2-4 % of the stream against "new before re-send".
    """
    if cost == _COST_RESEND:
        return 100
    if cost == _COST_NEW:
        return 1000
    return 0


@njit(cache=True, nogil=True)
def _adjacency(tris, off, lst):
    """Triangle across each edge: its index, -1 for a border edge, -2 when several share it."""
    T = tris.shape[0]
    adj = np.full((T, 3), -1, np.int32)
    for t in range(T):
        for k in range(3):
            a = tris[t, k]
            b = tris[t, (k + 1) % 3]
            for j in range(off[a], off[a + 1]):
                s = lst[j]
                if s != t and (tris[s, 0] == b or tris[s, 1] == b or tris[s, 2] == b):
                    adj[t, k] = s if adj[t, k] == -1 else -2
    return adj


@njit(cache=True, nogil=True)
def _open_neighbours(tris, t, adj, off, lst, visited):
    """Unvisited triangles sharing an edge with t (how much of t's surroundings is still open)."""
    c = 0
    for k in range(3):
        s = adj[t, k]
        if s >= 0:
            if not visited[s]:
                c += 1
        elif s == -2:
            a = tris[t, k]
            b = tris[t, (k + 1) % 3]
            for j in range(off[a], off[a + 1]):
                s = lst[j]
                if s != t and not visited[s]:
                    if tris[s, 0] == b or tris[s, 1] == b or tris[s, 2] == b:
                        c += 1
                        break
    return c


@njit(cache=True, nogil=True)
def _candidate(tris, adj, off, lst, visited, sent, pushed_at, npush, t, a, n, p, q, code):
    """Score of continuing into triangle t (on edge a-n) if the strip orients it p -> q."""
    if visited[t]:
        return 1 << 30, -1
    if not (tris[t, 0] == a or tris[t, 1] == a or tris[t, 2] == a):
        return 1 << 30, -1
    x = _third(tris, t, a, n)
    if x < 0 or not _orientation_ok(tris, t, p, q):
        return 1 << 30, -1
    score = _step_weight(_vertex_cost(x, sent, pushed_at, npush))
    score += 30 * _open_neighbours(tris, t, adj, off, lst, visited)
    if code == 2:
        score += 1
    return score, x


@njit(cache=True, nogil=True)
def _best_step(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, n, ccw, cur):
    """The best continuation of window (o, m, n) = triangle `cur`: (score, triangle, third vertex, code)."""
    best_score = 1 << 30
    best_t = -1
    best_x = -1
    best_code = 3
    for code in (3, 2):
        a = m if code == 3 else o
        # orientation the strip would give the next triangle (compressed-geometry.md 10)
        if code == 3:
            p, q = (m, n) if not ccw else (n, m)
        else:
            p, q = (o, n) if ccw else (n, o)
        across = -2
        for k in range(3):
            e0 = tris[cur, k]
            e1 = tris[cur, (k + 1) % 3]
            if (e0 == a and e1 == n) or (e0 == n and e1 == a):
                across = adj[cur, k]
        if across >= 0:
            score, x = _candidate(tris, adj, off, lst, visited, sent, pushed_at, npush, across, a, n, p, q, code)
            if x >= 0 and score < best_score:
                best_score, best_t, best_x, best_code = score, across, x, code
        elif across == -2:          # several triangles on this edge: look at all of them
            for j in range(off[n], off[n + 1]):
                t = lst[j]
                score, x = _candidate(tris, adj, off, lst, visited, sent, pushed_at, npush, t, a, n, p, q, code)
                if x >= 0 and score < best_score:
                    best_score, best_t, best_x, best_code = score, t, x, code
    return best_score, best_t, best_x, best_code


@njit(cache=True, nogil=True)
def _best_step_code(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, n, ccw, cur, only):
    """`_best_step` restricted to one replacement code."""
    best_score = 1 << 30
    best_t = -1
    best_x = -1
    best_code = 3
    for code in (3, 2):
        if code != only:
            continue
        a = m if code == 3 else o
        # orientation the strip would give the next triangle (compressed-geometry.md 10)
        if code == 3:
            p, q = (m, n) if not ccw else (n, m)
        else:
            p, q = (o, n) if ccw else (n, o)
        across = -2
        for k in range(3):
            e0 = tris[cur, k]
            e1 = tris[cur, (k + 1) % 3]
            if (e0 == a and e1 == n) or (e0 == n and e1 == a):
                across = adj[cur, k]
        if across >= 0:
            score, x = _candidate(tris, adj, off, lst, visited, sent, pushed_at, npush, across, a, n, p, q, code)
            if x >= 0 and score < best_score:
                best_score, best_t, best_x, best_code = score, across, x, code
        elif across == -2:          # several triangles on this edge: look at all of them
            for j in range(off[n], off[n + 1]):
                t = lst[j]
                score, x = _candidate(tris, adj, off, lst, visited, sent, pushed_at, npush, t, a, n, p, q, code)
                if x >= 0 and score < best_score:
                    best_score, best_t, best_x, best_code = score, t, x, code
    return best_score, best_t, best_x, best_code


@njit(cache=True, nogil=True)
def _best_step_ahead(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, n, ccw, cur):
    """`_best_step` with one step of lookahead when both strip and fan steps are possible."""
    s3, t3, x3, _ = _best_step_code(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, n, ccw, cur, 3)
    s2, t2, x2, _ = _best_step_code(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, n, ccw, cur, 2)
    if t3 < 0 or t2 < 0:
        return (s3, t3, x3, 3) if t2 < 0 else (s2, t2, x2, 2)
    visited[t3] = True
    a3, b3, c3, d3 = _best_step(tris, adj, off, lst, visited, sent, pushed_at, npush, m, n, x3, not ccw, t3)
    visited[t3] = False
    visited[t2] = True
    a2, b2, c2, d2 = _best_step(tris, adj, off, lst, visited, sent, pushed_at, npush, o, n, x2, ccw, t2)
    visited[t2] = False
    total3 = s3 + AHEAD_W * (a3 if b3 >= 0 else AHEAD_DEAD) // 10
    total2 = s2 + AHEAD_W * (a2 if b2 >= 0 else AHEAD_DEAD) // 10
    return (s3, t3, x3, 3) if total3 <= total2 else (s2, t2, x2, 2)


@njit(cache=True, nogil=True)
def _walk(tris, n, order, row_limit):
    """Pass 1: the generalized strip sequence (vertex, replacement code)."""
    T = tris.shape[0]
    off, lst = _incidence(tris, n)
    adj = _adjacency(tris, off, lst)
    visited = np.zeros(T, np.bool_)
    vleft = np.zeros(n, np.int64)
    for v in range(n):
        vleft[v] = off[v + 1] - off[v]
    sent = np.zeros(n, np.bool_)
    pushed_at = np.full(n, _NEVER, np.int64)
    ring = np.full(BUFFER_SIZE, -1, np.int64)
    npush = 0
    out_v = np.empty(3 * T, np.int32)
    out_c = np.empty(3 * T, np.int32)
    nout = 0
    stack = np.empty(3 * T, np.int32)
    nstack = 0
    gptr = 0
    remaining = T
    o = m = nn = -1
    ccw = True
    have = False
    cur = -1
    row_pushes = 0
    row_refs = 0
    fresh_run = 0
    row_start = 0
    while remaining > 0:
        take = False
        t = -1
        x = -1
        code = 3
        if have:
            score, t, x, code = _best_step_ahead(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, nn, ccw, cur)
            if t >= 0:
                take = True
                needs_push = _vertex_cost(x, sent, pushed_at, npush) != _COST_REF and vleft[x] > 1
                if needs_push and row_pushes >= row_limit:
                    take = False      # the row is as wide as the buffer allows: start the next one
                if needs_push and row_refs > 0 and fresh_run >= FRESH_RUN:
                    take = False      # past the end of the row it runs along: start the next one
        if take:
            visited[t] = True
            cur = t
            remaining -= 1
            for k in range(3):
                vleft[tris[t, k]] -= 1
            if code == 3:
                o, m, nn = m, nn, x
                ccw = not ccw
            else:
                m, nn = nn, x
            out_v[nout] = x
            out_c[nout] = code
            nout += 1
            if _vertex_cost(x, sent, pushed_at, npush) == _COST_REF:
                row_refs += 1
                fresh_run = 0
            else:
                fresh_run += 1
                sent[x] = True
                if vleft[x] > IN_WINDOW_SLACK:     # likely still needed once it leaves the window
                    pushed_at[x] = npush
                    ring[npush % BUFFER_SIZE] = x
                    npush += 1
                    row_pushes += 1
            stack[nstack] = x
            nstack += 1
            continue
        # restart: first a triangle the walk has closed in (no open neighbour) while its
        # vertices are still buffered -- later it would cost re-sends
        seed_t = -1
        seed_v = -1
        for age in range(BUFFER_SIZE - 1, -1, -1):
            p = npush - 1 - age
            if p < 0 or seed_t >= 0:
                continue
            v = ring[p % BUFFER_SIZE]
            if v < 0 or pushed_at[v] != p or vleft[v] == 0:
                continue
            for j in range(off[v], off[v + 1]):
                s = lst[j]
                if visited[s] or _open_neighbours(tris, s, adj, off, lst, visited) > HOLE_OPEN:
                    continue
                waste = 0
                for k in range(3):
                    waste += _step_weight(_vertex_cost(tris[s, k], sent, pushed_at, npush))
                if waste < 100:
                    seed_t = s
                    seed_v = v
                    break
        # else next to the oldest buffered vertex that still has triangles to draw
        for p in range(max(row_start, npush - BUFFER_SIZE), npush):
            v = ring[p % BUFFER_SIZE]
            if v >= 0 and pushed_at[v] == p and vleft[v] > 0:
                seed_v = v
                break
        for age in range(BUFFER_SIZE - 1, -1, -1):
            if seed_v >= 0:
                break
            p = npush - 1 - age
            if p < 0:
                continue
            v = ring[p % BUFFER_SIZE]
            if v >= 0 and pushed_at[v] == p and vleft[v] > 0:
                seed_v = v
                break
        while seed_v < 0 and nstack > 0:
            nstack -= 1
            if vleft[stack[nstack]] > 0:
                seed_v = stack[nstack]
        if seed_t >= 0:
            pass
        elif seed_v >= 0:
            best = 1 << 30
            for j in range(off[seed_v], off[seed_v + 1]):
                s = lst[j]
                if visited[s]:
                    continue
                c = 0
                for k in range(3):
                    c += _step_weight(_vertex_cost(tris[s, k], sent, pushed_at, npush))
                c += 10 * _open_neighbours(tris, s, adj, off, lst, visited)
                if c < best:
                    best, seed_t = c, s
        else:
            while visited[order[gptr]]:
                gptr += 1
            seed_t = order[gptr]
        # the rotation and direction that continue best
        best = 1 << 30
        bo = bm = bn = -1
        bccw = True
        for k in range(3):
            for flip in range(2):
                if flip == 0:
                    a, b, c = tris[seed_t, k], tris[seed_t, (k + 1) % 3], tris[seed_t, (k + 2) % 3]
                    cw = True
                else:
                    a, b, c = tris[seed_t, (k + 1) % 3], tris[seed_t, k], tris[seed_t, (k + 2) % 3]
                    cw = False
                visited[seed_t] = True
                sc, st, sx, scode = _best_step(tris, adj, off, lst, visited, sent, pushed_at, npush, a, b, c, cw, seed_t)
                visited[seed_t] = False
                if st < 0:
                    sc = 1 << 20
                if sc < best:
                    best, bo, bm, bn, bccw = sc, a, b, c, cw
        visited[seed_t] = True
        remaining -= 1
        for k in range(3):
            vleft[tris[seed_t, k]] -= 1
        o, m, nn, ccw = bo, bm, bn, bccw
        cur = seed_t
        have = True
        row_pushes = 0
        row_refs = 0
        fresh_run = 0
        row_start = npush
        for k in range(3):
            v = (o, m, nn)[k]
            out_v[nout] = v
            out_c[nout] = (1 if ccw else 0) if k == 0 else 3
            nout += 1
            if _vertex_cost(v, sent, pushed_at, npush) != _COST_REF:
                sent[v] = True
                if vleft[v] > min(k, IN_WINDOW_SLACK):
                    pushed_at[v] = npush
                    ring[npush % BUFFER_SIZE] = v
                    npush += 1
            stack[nstack] = v
            nstack += 1
    return out_v[:nout].copy(), out_c[:nout].copy()


@njit(cache=True, nogil=True)
def _simulate(vertex, n, allow_push, is_ref, ref_index, push):
    pushed_at = np.full(n, _NEVER, np.int64)
    npush = 0
    for i in range(vertex.shape[0]):
        v = vertex[i]
        age = npush - 1 - pushed_at[v]
        if pushed_at[v] != _NEVER and age < BUFFER_SIZE:
            is_ref[i] = True
            ref_index[i] = age
            push[i] = False
        else:
            is_ref[i] = False
            ref_index[i] = 0
            push[i] = allow_push[i]
            if push[i]:
                pushed_at[v] = npush
                npush += 1


@njit(cache=True, nogil=True)
def _assign_buffer(vertex, n):
    """Pass 2: push only vertices whose next use is then a buffer reference."""
    L = vertex.shape[0]
    nxt = np.full(L, -1, np.int64)
    last = np.full(n, -1, np.int64)
    for i in range(L - 1, -1, -1):
        nxt[i] = last[vertex[i]]
        last[vertex[i]] = i
    allow = (nxt >= 0) & (nxt - np.arange(L) <= PUSH_REACH)
    is_ref = np.zeros(L, np.bool_)
    ref_index = np.zeros(L, np.int32)
    push = np.zeros(L, np.bool_)
    for _ in range(6):
        _simulate(vertex, n, allow, is_ref, ref_index, push)
        changed = False
        for i in range(L):
            if push[i] and not is_ref[nxt[i]]:
                allow[i] = False
                changed = True
        if not changed:
            break
    _simulate(vertex, n, allow, is_ref, ref_index, push)
    return is_ref, ref_index, push
