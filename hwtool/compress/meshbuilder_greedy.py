"""The greedy strip walk, kept for meshes the row walk handles badly (spec 12.3, 12.4).

`meshbuilder.build_mesh` runs it only when the row walk sends more than
`meshbuilder.GREEDY_TRY` vertices per triangle on a mesh of bounded size and
valence (measured: CAD meshes with long thin fans, where BFS levels are a poor
guide; 0.62 against 0.78 vertex commands per triangle on 1002_tray_bottom.STL).
Its restart search scans the triangles around buffered vertices and their
neighbours, so it is quadratic in the valence: the caller keeps it away from
high-valence vertices.

A walk with a simulated mesh buffer and one step of lookahead: a strip runs
along the row just built, re-using its pushed vertices, and a new row starts
next to the oldest buffered vertex that still has triangles to draw (Deering
1995, section 4; Hoppe 1999).  Strips continue through both strip steps
(code 3) and fan steps (code 2); a step is taken only when the strip
reproduces the triangle's own orientation (compressed-geometry.md section 10).
"""

from __future__ import annotations

import numpy as np

from .aot import entry, njit
from .meshbuilder_buffer import BUFFER_SIZE, NEVER
from .meshbuilder_graph import _incidence
from .meshbuilder_rows import _orientation_ok, _third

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


@njit(cache=True, nogil=True)
def _vertex_cost(x, sent, pushed_at, npush):
    if pushed_at[x] != NEVER and npush - 1 - pushed_at[x] < BUFFER_SIZE:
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
    return _best_step_code(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, n, ccw, cur, 0)


@njit(cache=True, nogil=True)
def _best_step_code(tris, adj, off, lst, visited, sent, pushed_at, npush, o, m, n, ccw, cur, only):
    """`_best_step` restricted to replacement code `only` (0: either)."""
    best_score = 1 << 30
    best_t = -1
    best_x = -1
    best_code = 3
    for code in (3, 2):
        if only and code != only:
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
def best_rotation(tris, adj, off, lst, visited, sent, pushed_at, npush, seed_t):
    """The window (o, m, n) and orientation flag of a new strip at triangle `seed_t`: of its
    three rotations in both directions, the one whose best next step scores best."""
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
            sc, step, _, _ = _best_step(tris, adj, off, lst, visited, sent, pushed_at, npush, a, b, c, cw,
                                        seed_t)
            visited[seed_t] = False
            if step < 0:
                sc = 1 << 20
            if sc < best:
                best, bo, bm, bn, bccw = sc, a, b, c, cw
    return bo, bm, bn, bccw


@njit(cache=True, nogil=True)
def buffered_start_vertex(ring, pushed_at, vleft, npush, row_start, stack, nstack):
    """The vertex a new strip starts next to when no closed-in triangle is buffered: the
    oldest buffered vertex of the current row with triangles left, else the oldest buffered
    one, else the latest output vertex with triangles left (popping the output stack);
    returns (vertex or -1, the stack's new size)."""
    for p in range(max(row_start, npush - BUFFER_SIZE), npush):
        v = ring[p % BUFFER_SIZE]
        if v >= 0 and pushed_at[v] == p and vleft[v] > 0:
            return v, nstack
    for age in range(BUFFER_SIZE - 1, -1, -1):
        p = npush - 1 - age
        if p < 0:
            continue
        v = ring[p % BUFFER_SIZE]
        if v >= 0 and pushed_at[v] == p and vleft[v] > 0:
            return v, nstack
    while nstack > 0:
        nstack -= 1
        if vleft[stack[nstack]] > 0:
            return stack[nstack], nstack
    return -1, nstack


@entry
@njit(cache=True, nogil=True)
def greedy_walk(tris, n, order, row_limit, fan_valence):
    """Pass 1: the generalized strip sequence (vertex, replacement code).

    A fan step (code 2, around the window's oldest vertex) around a vertex of at least
    `fan_valence` triangles is exempt from the rules that end a row (`row_limit` pushes,
    FRESH_RUN new vertices): the fan's centre stays in the strip window while the fan is
    finished, where another strip would need it from the buffer (`meshbuilder.HUB_FAN`:
    the cheaper of the runs with and without the exemption is kept).
    """
    T = tris.shape[0]
    off, lst = _incidence(tris, n, np.arange(T))
    adj = _adjacency(tris, off, lst)
    visited = np.zeros(T, np.bool_)
    vleft = np.zeros(n, np.int64)
    for v in range(n):
        vleft[v] = off[v + 1] - off[v]
    sent = np.zeros(n, np.bool_)
    pushed_at = np.full(n, NEVER, np.int64)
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
                hub_fan = code == 2 and off[o + 1] - off[o] >= fan_valence
                if needs_push and row_pushes >= row_limit and not hub_fan:
                    take = False      # the row is as wide as the buffer allows: start the next one
                if needs_push and row_refs > 0 and fresh_run >= FRESH_RUN and not hub_fan:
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
        if seed_t < 0:
            seed_v, nstack = buffered_start_vertex(ring, pushed_at, vleft, npush, row_start, stack, nstack)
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
        o, m, nn, ccw = best_rotation(tris, adj, off, lst, visited, sent, pushed_at, npush, seed_t)
        visited[seed_t] = True
        remaining -= 1
        for k in range(3):
            vleft[tris[seed_t, k]] -= 1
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
