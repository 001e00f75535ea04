"""The greedy walk with its choices made by rollouts (spec 12.3, 12.4; compressed-geometry.md
section 10), for small meshes the cheap walks handle badly (CAD parts).

`meshbuilder_greedy.greedy_walk` decides by fixed rules where a strip ends (a row of
`row_limit` pushes, FRESH_RUN new vertices past the row it follows), which of the two
strip steps it takes, and where the next strip starts (a closed-in triangle whose
corners are buffered, else next to the oldest buffered vertex with triangles left).  On
CAD parts (hubs of valence 10-54, long thin fans, few BFS levels) those rules leave many
sent vertices behind with triangles still to draw.  Here the choices are tried: before
every step that sends a vertex, the step, the other strip step and ending the strip
there; at every restart, the default rule's start, the best triangle of each buffered
vertex with triangles left (newest first) and the steps the row rules refused.  Each is
judged by a rollout: the greedy rules run on a copy of the walk's state for
ROLLOUT_TRIANGLES triangles, charged SEND_CHARGE per sent vertex, RESTART_CHARGE per
restart and SEND_CHARGE per sent vertex it leaves outside the buffer and the strip window
with triangles left (a later re-send), that cost summed at checkpoints every CHECK_STEP
triangles.  The cheapest is taken, the default on a tie.
Every step is one the greedy walk could take (`_best_step_code`: only where the strip
reproduces the triangle's own orientation), so every triangle comes out exactly once in
its own orientation; the start order is used only as `greedy_walk` uses it (the walk
cache's key holds).

Measured (after the repair pass; vertex commands per triangle, bits per triangle at 16 /
11-bit positions; before: the cheapest of the row walk, its mirror and the greedy walk,
repaired): 1002_tray_bottom 0.6215 -> 0.5814, 40.61 -> 38.34, 31.32 -> 29.65; ADIS16480
0.6179 -> 0.5697, 39.56 -> 37.00, 30.31 -> 28.51; pirate 0.6265 -> 0.6068, 40.71 -> 38.80,
31.30 -> 29.74.  Variants tried are in docs/encoder.md ("Known limits", session 7).  It
is slow (about 0.1 ms per triangle: three rollouts per sent vertex, up to 19 per
restart), so `meshbuilder.build_mesh` runs it only on meshes of at most
ROLLOUT_MAX_TRIANGLES whose cheap walks re-send more than ROLLOUT_RESENDS per triangle.
"""

from __future__ import annotations

import numpy as np

from .aot import entry, njit
from .meshbuilder_graph import _incidence
from .meshbuilder_buffer import BUFFER_SIZE, NEVER
from .meshbuilder_graph import _edge_adjacency
from .meshbuilder_greedy import (_COST_REF, FRESH_RUN, HOLE_OPEN, IN_WINDOW_SLACK,
                                 _best_step_ahead, _best_step_code, _open_neighbours, _step_weight,
                                 _vertex_cost, best_rotation, buffered_start_vertex)

# Triangles each rollout draws, and the most starts tried at a restart.  A rollout's cost
# is summed at checkpoints: after FIRST_CHECK triangles, then every CHECK_STEP more (8, 12,
# ..., 32): the cost at one horizon depends on where that horizon falls (a strip's end or
# its middle), the sum less so.
ROLLOUT_TRIANGLES = 32
ROLLOUT_STARTS = 17
FIRST_CHECK = 8
CHECK_STEP = 4
# A rollout's charges, in bits: a send is 51 less the reference it replaces (9); a restart
# is two more references, but charged as measured best (18 and 30 end more strips: more
# restarts than the sends they save are worth in the stream).
SEND_CHARGE = 42
RESTART_CHARGE = 45
# A rollout starts with this many of the newest entries of the walk's stack of outputs.
STACK_TOP = 64
# A start is looked for among the first SCAN_OPEN open triangles of a vertex (all of them on
# the CAD parts, valence <= 54), so that a fan cap of valence 5,000 costs no more.
SCAN_OPEN = 64

# Slots of the walk's scalar state.
_NPUSH, _NSTACK, _GPTR, _REMAINING, _O, _M, _N, _CCW, _HAVE, _CUR = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
_ROW_PUSHES, _ROW_REFS, _FRESH, _ROW_START, _NOUT, _SENDS, _RESTARTS = 10, 11, 12, 13, 14, 15, 16
_NLOG = 17
_NSLOTS = 18


@njit(cache=True, nogil=True)
def _apply_step(tris, vleft, sent, pushed_at, ring, stack, visited, st, out_v, out_c, tlog, t, x,
                code):
    """Take strip step (t, x, code): `greedy_walk`'s bookkeeping of a step (t logged in tlog)."""
    npush = st[_NPUSH]
    is_ref = _vertex_cost(x, sent, pushed_at, npush) == _COST_REF
    visited[t] = True
    tlog[st[_NLOG]] = t
    st[_NLOG] += 1
    st[_CUR] = t
    st[_REMAINING] -= 1
    for k in range(3):
        vleft[tris[t, k]] -= 1
    if code == 3:
        st[_O] = st[_M]
        st[_M] = st[_N]
        st[_N] = x
        st[_CCW] = 1 - st[_CCW]
    else:
        st[_M] = st[_N]
        st[_N] = x
    out_v[st[_NOUT]] = x
    out_c[st[_NOUT]] = code
    st[_NOUT] += 1
    if is_ref:
        st[_ROW_REFS] += 1
        st[_FRESH] = 0
    else:
        st[_FRESH] += 1
        st[_SENDS] += 1
        sent[x] = True
        if vleft[x] > IN_WINDOW_SLACK:
            pushed_at[x] = npush
            ring[npush % BUFFER_SIZE] = x
            st[_NPUSH] = npush + 1
            st[_ROW_PUSHES] += 1
    stack[st[_NSTACK]] = x
    st[_NSTACK] += 1


@njit(cache=True, nogil=True)
def _steps(tris, adj, off, lst, row_limit, visited, vleft, sent, pushed_at, ring,
           stack, st, out_v, out_c, tlog, stop, held, ask):
    """Strip steps until the walk needs a restart (returns 1; 2 when only the row rules
    stopped it, the step it refused in `held`: triangle, vertex, code), until a step would
    send a vertex when `ask` (returns 3, the step in `held`), or until at most `stop`
    triangles are left (returns 0): `greedy_walk`'s step loop, without its hub fans."""
    while st[_REMAINING] > stop:
        if st[_HAVE] == 0:
            return 1
        npush = st[_NPUSH]
        score, t, x, code = _best_step_ahead(tris, adj, off, lst, visited, sent, pushed_at, npush,
                                             st[_O], st[_M], st[_N], st[_CCW] != 0, st[_CUR])
        if t < 0:
            st[_HAVE] = 0
            return 1
        needs_push = _vertex_cost(x, sent, pushed_at, npush) != _COST_REF and vleft[x] > 1
        if needs_push and (st[_ROW_PUSHES] >= row_limit or (
                st[_ROW_REFS] > 0 and st[_FRESH] >= FRESH_RUN)):
            st[_HAVE] = 0
            held[0] = t
            held[1] = x
            held[2] = code
            return 2
        if ask and needs_push:
            held[0] = t
            held[1] = x
            held[2] = code
            return 3
        _apply_step(tris, vleft, sent, pushed_at, ring, stack, visited, st, out_v, out_c, tlog, t, x,
                    code)
    return 0


@njit(cache=True, nogil=True)
def _skip_drawn(v, vptr, off, lst, visited):
    """Move v's pointer past the drawn triangles at the front of its list (the walk's own
    state only: the rollouts' states have drawn at least those)."""
    j = vptr[v]
    while j < off[v + 1] and visited[lst[j]]:
        j += 1
    vptr[v] = j


@njit(cache=True, nogil=True)
def _start_at(tris, adj, off, lst, vptr, visited, sent, pushed_at, npush, v):
    """Of v's first SCAN_OPEN open triangles, the one whose corners cost least (buffered,
    then new, then re-sent), or -1."""
    best = 1 << 30
    seed = -1
    seen = 0
    for j in range(vptr[v], off[v + 1]):
        s = lst[j]
        if visited[s]:
            continue
        seen += 1
        if seen > SCAN_OPEN:
            break
        c = 0
        for k in range(3):
            c += _step_weight(_vertex_cost(tris[s, k], sent, pushed_at, npush))
        c += 10 * _open_neighbours(tris, s, adj, off, lst, visited)
        if c < best:
            best = c
            seed = s
    return seed


@njit(cache=True, nogil=True)
def _default_seed(tris, adj, off, lst, vptr, order, visited, vleft, sent, pushed_at, ring, stack,
                  st):
    """`greedy_walk`'s restart rule: the triangle its next strip starts from (looking at the
    first SCAN_OPEN open triangles of a vertex)."""
    npush = st[_NPUSH]
    seed_t = -1
    for age in range(BUFFER_SIZE - 1, -1, -1):
        p = npush - 1 - age
        if p < 0 or seed_t >= 0:
            continue
        v = ring[p % BUFFER_SIZE]
        if v < 0 or pushed_at[v] != p or vleft[v] == 0:
            continue
        seen = 0
        for j in range(vptr[v], off[v + 1]):
            s = lst[j]
            if visited[s]:
                continue
            seen += 1
            if seen > SCAN_OPEN:
                break
            if _open_neighbours(tris, s, adj, off, lst, visited) > HOLE_OPEN:
                continue
            waste = 0
            for k in range(3):
                waste += _step_weight(_vertex_cost(tris[s, k], sent, pushed_at, npush))
            if waste < 100:
                seed_t = s
                break
    if seed_t >= 0:
        return seed_t
    seed_v, nstack = buffered_start_vertex(ring, pushed_at, vleft, npush, st[_ROW_START], stack, st[_NSTACK])
    st[_NSTACK] = nstack
    if seed_v >= 0:
        return _start_at(tris, adj, off, lst, vptr, visited, sent, pushed_at, npush, seed_v)
    g = st[_GPTR]
    while visited[order[g]]:
        g += 1
    st[_GPTR] = g
    return order[g]


@njit(cache=True, nogil=True)
def _restart(tris, adj, off, lst, visited, vleft, sent, pushed_at, ring, stack, st, out_v, out_c,
             tlog, seed_t):
    """A new strip at `seed_t`, in the rotation and direction that continue best."""
    npush = st[_NPUSH]
    bo, bm, bn, bccw = best_rotation(tris, adj, off, lst, visited, sent, pushed_at, npush, seed_t)
    visited[seed_t] = True
    tlog[st[_NLOG]] = seed_t
    st[_NLOG] += 1
    st[_REMAINING] -= 1
    for k in range(3):
        vleft[tris[seed_t, k]] -= 1
    st[_O] = bo
    st[_M] = bm
    st[_N] = bn
    st[_CCW] = 1 if bccw else 0
    st[_CUR] = seed_t
    st[_HAVE] = 1
    st[_ROW_PUSHES] = 0
    st[_ROW_REFS] = 0
    st[_FRESH] = 0
    st[_ROW_START] = npush
    st[_RESTARTS] += 1
    for k in range(3):
        v = (bo, bm, bn)[k]
        out_v[st[_NOUT]] = v
        out_c[st[_NOUT]] = (1 if bccw else 0) if k == 0 else 3
        st[_NOUT] += 1
        if _vertex_cost(v, sent, pushed_at, st[_NPUSH]) != _COST_REF:
            sent[v] = True
            st[_SENDS] += 1
            if vleft[v] > min(k, IN_WINDOW_SLACK):
                pushed_at[v] = st[_NPUSH]
                ring[st[_NPUSH] % BUFFER_SIZE] = v
                st[_NPUSH] += 1
        stack[st[_NSTACK]] = v
        st[_NSTACK] += 1


@njit(cache=True, nogil=True)
def _is_stranded(v, sent, vleft, pushed_at, st):
    """Whether v is sent, has triangles left, and is neither buffered nor in the strip window."""
    if not sent[v] or vleft[v] == 0:
        return False
    if pushed_at[v] != NEVER and st[_NPUSH] - 1 - pushed_at[v] < BUFFER_SIZE:
        return False
    return st[_HAVE] == 0 or (v != st[_O] and v != st[_M] and v != st[_N])


@njit(cache=True, nogil=True)
def _stranded_change(vs, nv, sent, vleft, pushed_at, st, r_sent, r_vleft, r_pushed, r_st, stamp,
                     stamps):
    """Vertices stranded after a rollout less those stranded before it, over the vertices
    `vs[:nv]` it can have changed (its outputs, the window and the buffer it started with)."""
    stamps[0] += 1
    c = 0
    for i in range(nv):
        v = vs[i]
        if stamp[v] == stamps[0]:
            continue
        stamp[v] = stamps[0]
        c += int(_is_stranded(v, r_sent, r_vleft, r_pushed, r_st)) - \
            int(_is_stranded(v, sent, vleft, pushed_at, st))
    return c


@njit(cache=True, nogil=True)
def _sync(vs, lo, hi, ts, t_lo, t_hi, visited, vleft, sent, pushed_at, r_visited, r_vleft, r_sent,
          r_pushed):
    """The rollouts' copy of the state made equal to the walk's again for vertices vs[lo:hi]
    and triangles ts[t_lo:t_hi] (everything a rollout or a step can have changed: its
    outputs with the window and the buffer it started from, and the triangles it drew)."""
    for i in range(lo, hi):
        v = vs[i]
        r_vleft[v] = vleft[v]
        r_sent[v] = sent[v]
        r_pushed[v] = pushed_at[v]
    for i in range(t_lo, t_hi):
        r_visited[ts[i]] = visited[ts[i]]


@njit(cache=True, nogil=True)
def _rollout(tris, adj, off, lst, vptr, order, row_limit, horizon, start, held,
             visited, vleft, sent, pushed_at, ring, stack, st,
             r_visited, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_st, r_out_v, r_out_c, r_held,
             stamp, stamps, r_tlog):
    """The cost of starting at triangle `start` (-1: taking the step held[0:3] instead, -2:
    the other step, held[3:6]) and going on by the greedy rules for `horizon` triangles, on
    the rollouts' copy of the state (equal to the walk's again on return)."""
    r_ring[:] = ring
    # the top of the stack only (it matters only when nothing buffered has triangles left)
    k = min(st[_NSTACK], STACK_TOP)
    r_stack[:k] = stack[st[_NSTACK] - k:st[_NSTACK]]
    r_st[:] = st
    r_st[_NSTACK] = k
    r_st[_NOUT] = 0
    r_st[_NLOG] = 0
    if start >= 0:
        _restart(tris, adj, off, lst, r_visited, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_st,
                 r_out_v, r_out_c, r_tlog, start)
    elif start == -2:
        r_st[_HAVE] = 1
        _apply_step(tris, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_visited, r_st, r_out_v,
                    r_out_c, r_tlog, held[3], held[4], held[5])
    else:
        r_st[_HAVE] = 1
        _apply_step(tris, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_visited, r_st, r_out_v,
                    r_out_c, r_tlog, held[0], held[1], held[2])
    cost = 0
    nv = 0
    drawn = min(FIRST_CHECK, horizon)
    while True:
        stop = max(st[_REMAINING] - drawn, 0)
        while r_st[_REMAINING] > stop:
            if _steps(tris, adj, off, lst, row_limit, r_visited, r_vleft, r_sent, r_pushed,
                      r_ring, r_stack, r_st, r_out_v, r_out_c, r_tlog, stop, r_held, False) == 0:
                break
            s = _default_seed(tris, adj, off, lst, vptr, order, r_visited, r_vleft, r_sent, r_pushed, r_ring,
                              r_stack, r_st)
            _restart(tris, adj, off, lst, r_visited, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_st,
                     r_out_v, r_out_c, r_tlog, s)
        nv = r_st[_NOUT]
        for k in range(BUFFER_SIZE):
            if ring[k] >= 0:
                r_out_v[nv] = ring[k]
                nv += 1
        for k in (_O, _M, _N):
            r_out_v[nv] = st[k]
            nv += 1
        cost += SEND_CHARGE * (r_st[_SENDS] - st[_SENDS]) + \
            RESTART_CHARGE * (r_st[_RESTARTS] - st[_RESTARTS]) + \
            SEND_CHARGE * _stranded_change(r_out_v, nv, sent, vleft, pushed_at, st, r_sent, r_vleft,
                                           r_pushed, r_st, stamp, stamps)
        if drawn >= horizon:
            break
        drawn = min(drawn + CHECK_STEP, horizon)
    _sync(r_out_v, 0, nv, r_tlog, 0, r_st[_NLOG], visited, vleft, sent, pushed_at, r_visited,
          r_vleft, r_sent, r_pushed)
    return cost


@entry
@njit(cache=True, nogil=True)
def rollout_walk(tris, n, order, row_limit, horizon, max_starts):
    """Pass 1 as `greedy_walk` (vertex, replacement code): each sending step weighed against
    the other strip step and ending the strip, each restart the cheapest of up to
    `max_starts` starts and the steps the rules refused, by rollouts of `horizon` triangles.
    The rollouts' copy of the state (r_*) is kept equal to the walk's by `_sync` over the
    vertices each step and rollout touched, not copied whole."""
    T = tris.shape[0]
    off, lst = _incidence(tris, n, np.arange(T))
    adj = _edge_adjacency(tris, n, off, lst)
    visited = np.zeros(T, np.bool_)
    vleft = np.zeros(n, np.int64)
    for v in range(n):
        vleft[v] = off[v + 1] - off[v]
    sent = np.zeros(n, np.bool_)
    pushed_at = np.full(n, NEVER, np.int64)
    ring = np.full(BUFFER_SIZE, -1, np.int64)
    stack = np.empty(3 * T, np.int32)
    st = np.zeros(_NSLOTS, np.int64)
    st[_REMAINING] = T
    out_v = np.empty(3 * T, np.int32)
    out_c = np.empty(3 * T, np.int32)
    held = np.zeros(6, np.int64)
    # the rollouts' copies
    r_visited = visited.copy()
    r_vleft = vleft.copy()
    r_sent = sent.copy()
    r_pushed = pushed_at.copy()
    r_ring = ring.copy()
    r_stack = np.empty(3 * T, np.int32)
    r_st = st.copy()
    r_out_v = np.empty(3 * T + BUFFER_SIZE + 3, np.int32)
    r_out_c = np.empty(3 * T, np.int32)
    r_held = np.zeros(6, np.int64)
    stamp = np.zeros(n, np.int64)
    stamps = np.zeros(1, np.int64)
    starts = np.empty(max_starts + 2, np.int64)
    synced = 0
    t_synced = 0
    window = np.zeros(3, np.int32)
    tlog = np.empty(T, np.int64)
    r_tlog = np.empty(T, np.int64)
    vptr = off[:-1].copy()
    while st[_REMAINING] > 0:
        why = _steps(tris, adj, off, lst, row_limit, visited, vleft, sent, pushed_at,
                     ring, stack, st, out_v, out_c, tlog, 0, held, True)
        if st[_REMAINING] == 0:
            break
        # the rollouts' copy catches up with the steps taken since the last rollouts
        _sync(out_v, synced, st[_NOUT], tlog, t_synced, st[_NLOG], visited, vleft, sent, pushed_at,
              r_visited, r_vleft, r_sent, r_pushed)
        _sync(window, 0, 3, tlog, 0, 0, visited, vleft, sent, pushed_at, r_visited, r_vleft, r_sent,
              r_pushed)
        for i in range(synced, st[_NOUT]):
            _skip_drawn(out_v[i], vptr, off, lst, visited)
        for i in range(3):
            _skip_drawn(window[i], vptr, off, lst, visited)
        synced = st[_NOUT]
        t_synced = st[_NLOG]
        window[0] = st[_O]
        window[1] = st[_M]
        window[2] = st[_N]
        if why == 3:
            # a step that sends a vertex: taken unless ending the row here is cheaper
            r_st[:] = st        # the rule reads the stack, pops only r_st's count
            s = _default_seed(tris, adj, off, lst, vptr, order, visited, vleft, sent, pushed_at, ring,
                              stack, r_st)
            c_on = _rollout(tris, adj, off, lst, vptr, order, row_limit, horizon, -1,
                            held, visited, vleft, sent, pushed_at, ring, stack, st,
                            r_visited, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_st, r_out_v,
                            r_out_c, r_held, stamp, stamps, r_tlog)
            c_end = _rollout(tris, adj, off, lst, vptr, order, row_limit, horizon, s,
                             held, visited, vleft, sent, pushed_at, ring, stack, st,
                             r_visited, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_st, r_out_v,
                             r_out_c, r_held, stamp, stamps, r_tlog)
            c_alt = 1 << 62
            _, t2, x2, c2 = _best_step_code(tris, adj, off, lst, visited, sent, pushed_at,
                                            st[_NPUSH], st[_O], st[_M], st[_N], st[_CCW] != 0,
                                            st[_CUR], 5 - held[2])
            if t2 >= 0:
                held[3] = t2
                held[4] = x2
                held[5] = c2
                c_alt = _rollout(tris, adj, off, lst, vptr, order, row_limit, horizon, -2,
                                 held, visited, vleft, sent, pushed_at, ring, stack, st,
                                 r_visited, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_st,
                                 r_out_v, r_out_c, r_held, stamp, stamps, r_tlog)
            if c_on <= c_end and c_on <= c_alt:
                _apply_step(tris, vleft, sent, pushed_at, ring, stack, visited, st, out_v, out_c, tlog,
                            held[0], held[1], held[2])
                continue
            if c_alt < c_end:
                _apply_step(tris, vleft, sent, pushed_at, ring, stack, visited, st, out_v, out_c, tlog,
                            held[3], held[4], held[5])
                continue
            st[_HAVE] = 0
        # candidate starts: the default rule's first (it wins ties), then each buffered vertex's
        r_st[:] = st
        starts[0] = _default_seed(tris, adj, off, lst, vptr, order, visited, vleft, sent, pushed_at, ring,
                                  stack, r_st)
        ns = 1
        npush = st[_NPUSH]
        for age in range(BUFFER_SIZE):
            if ns >= max_starts:
                break
            p = npush - 1 - age
            if p < 0:
                break
            v = ring[p % BUFFER_SIZE]
            if v < 0 or pushed_at[v] != p or vleft[v] == 0:
                continue
            s = _start_at(tris, adj, off, lst, vptr, visited, sent, pushed_at, npush, v)
            dup = False
            for i in range(ns):
                if starts[i] == s:
                    dup = True
            if s >= 0 and not dup:
                starts[ns] = s
                ns += 1
        if why >= 2:
            starts[ns] = -1
            ns += 1
            _, t2, x2, c2 = _best_step_code(tris, adj, off, lst, visited, sent, pushed_at, npush,
                                            st[_O], st[_M], st[_N], st[_CCW] != 0, st[_CUR],
                                            5 - held[2])
            if t2 >= 0:
                held[3] = t2
                held[4] = x2
                held[5] = c2
                starts[ns] = -2
                ns += 1
        best = 0
        if ns > 1:
            best_cost = 1 << 62
            for i in range(ns):
                cost = _rollout(tris, adj, off, lst, vptr, order, row_limit, horizon, starts[i],
                                held, visited, vleft, sent, pushed_at, ring, stack, st,
                                r_visited, r_vleft, r_sent, r_pushed, r_ring, r_stack, r_st, r_out_v,
                                r_out_c, r_held, stamp, stamps, r_tlog)
                if cost < best_cost:
                    best_cost = cost
                    best = i
        if starts[best] == -2:
            st[_HAVE] = 1
            _apply_step(tris, vleft, sent, pushed_at, ring, stack, visited, st, out_v, out_c, tlog, held[3],
                        held[4], held[5])
            continue
        if starts[best] < 0:
            st[_HAVE] = 1
            _apply_step(tris, vleft, sent, pushed_at, ring, stack, visited, st, out_v, out_c, tlog, held[0],
                        held[1], held[2])
            continue
        if best == 0:
            # the default rule's own side effects (stack pops, start pointer) as greedy_walk has them
            starts[0] = _default_seed(tris, adj, off, lst, vptr, order, visited, vleft, sent, pushed_at, ring,
                                      stack, st)
        _restart(tris, adj, off, lst, visited, vleft, sent, pushed_at, ring, stack, st, out_v, out_c,
                 tlog, starts[best])
    return out_v[:st[_NOUT]].copy(), out_c[:st[_NOUT]].copy()
