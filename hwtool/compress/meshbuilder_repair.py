"""A repair pass on a finished generalized mesh: triangles of a re-sent vertex moved to
where their corners are all buffered (spec 12.3, 12.4; compressed-geometry.md section 10).

A mesh buffer reference pushes nothing, so a strip made only of references can be put
at any strip boundary where all its vertices are buffered without changing what any
other reference finds there.  For each re-sent output vertex, the triangles that use
it (a contiguous run of its strip: the vertex enters the strip window there and leaves
it for good) are cut out; the strip's rest resumes by a restart on its window (same
orientation, so its later codes stay), and the run becomes such a strip of references
at the latest strip boundary before it (else the latest after it) where its corners
are buffered.  The change is kept only when the exact recount (`assign_buffer`, push
bits chosen again) sends fewer vertices and the 51 / 9 bit estimate drops too.

Measured (16-bit bits per triangle, vertex commands per triangle): 1002_tray_bottom
40.72 -> 40.61, 0.6241 -> 0.6215; ADIS16480 39.60 -> 39.56, 0.6196 -> 0.6179; pirate
40.78 -> 40.71, 0.6283 -> 0.6265; rocker-arm 36.83 -> 36.82, 0.5988 -> 0.5985; fandisk
none kept (a re-sent vertex's push there feeds the next row's references, which
cannot move).  `meshbuilder.build_mesh` runs it on meshes of at most
`REPAIR_MAX_TRIANGLES` triangles that send more than MIRROR_TRY vertices per triangle;
it costs 7-46 ms there (REPAIR_WORK bounds it).
"""

from __future__ import annotations

import numpy as np

from .aot import entry, njit
from .meshbuilder_rows import REF_BITS, SEND_BITS
from .meshbuilder_buffer import BUFFER_SIZE, assign_buffer

# The latest buffered intervals of a vertex looked at (a vertex has one per push).
MAX_INTERVALS = 4
# Restart a full scan of candidates this many outputs before the last change.
RESCAN_BACK = 200
# Moves tried times the sequence's length, at most (each move is recounted in full), in
# all and in the last phase (`repair`).
REPAIR_WORK = 2_000_000
LAST_PHASE_WORK = 1_000_000


@njit(cache=True, nogil=True)
def _windows(code):
    """Per output: the strip window after it, as output positions (-1 before the third),
    the orientation flag, and the position of its strip's restart."""
    L = code.shape[0]
    win = np.full((L, 3), -1, np.int64)
    ccw = np.zeros(L, np.bool_)
    start = np.zeros(L, np.int64)
    w0 = w1 = w2 = -1
    filled = 0
    flag = True
    s = 0
    for i in range(L):
        c = code[i]
        if c <= 1 or filled == 0:
            s = i
            w0 = i
            filled = 1
            flag = c != 0
        elif filled < 3:
            if filled == 1:
                w1 = i
            else:
                w2 = i
            filled += 1
        elif c == 3:
            w0, w1, w2 = w1, w2, i
            flag = not flag
        else:
            w1, w2 = w2, i
        start[i] = s
        if filled == 3:
            win[i, 0] = w0
            win[i, 1] = w1
            win[i, 2] = w2
            ccw[i] = flag
    return win, ccw, start


@njit(cache=True, nogil=True)
def _buffered_spans(vertex, push, n):
    """Per push (CSR by vertex, in push order) the outputs [lo, hi) before which a strip of
    references finds the vertex in the buffer: after the push, up to the 16th push after it."""
    L = vertex.shape[0]
    pushes = np.flatnonzero(push)
    P = pushes.shape[0]
    count = np.zeros(n + 1, np.int64)
    for k in range(P):
        count[vertex[pushes[k]] + 1] += 1
    for v in range(n):
        count[v + 1] += count[v]
    fill = count[:-1].copy()
    lo = np.empty(P, np.int64)
    hi = np.empty(P, np.int64)
    for k in range(P):
        v = vertex[pushes[k]]
        lo[fill[v]] = pushes[k] + 1
        hi[fill[v]] = pushes[k + 16] + 1 if k + 16 < P else L + 1
        fill[v] += 1
    return count, lo, hi


@njit(cache=True, nogil=True)
def _fit(vs, nv, off, lo, hi, restarts, before, after_from, L):
    """The latest restart position (or L: the end) before `before` at which all vertices
    vs[:nv] are buffered; else the latest from `after_from` on; -1 if none."""
    for side in range(2):
        a_lo = 0 if side == 0 else after_from
        a_hi = before + 1 if side == 0 else L + 1
        best = -1
        # intersect the latest MAX_INTERVALS spans of each vertex within [a_lo, a_hi)
        cand_lo = np.empty(MAX_INTERVALS, np.int64)
        cand_hi = np.empty(MAX_INTERVALS, np.int64)
        nc = 0
        v = vs[0]
        for k in range(off[v + 1] - 1, off[v] - 1, -1):
            if nc == MAX_INTERVALS:
                break
            s = max(lo[k], a_lo)
            e = min(hi[k], a_hi)
            if s < e:
                cand_lo[nc] = s
                cand_hi[nc] = e
                nc += 1
        for q in range(1, nv):
            u = vs[q]
            for c in range(nc):
                s_best = -1
                e_best = -1
                for k in range(off[u + 1] - 1, max(off[u] - 1, off[u + 1] - 1 - MAX_INTERVALS), -1):
                    s = max(lo[k], cand_lo[c])
                    e = min(hi[k], cand_hi[c])
                    if s < e and e > e_best:
                        s_best = s
                        e_best = e
                cand_lo[c] = s_best
                cand_hi[c] = e_best if s_best >= 0 else -1
        for c in range(nc):
            if cand_hi[c] <= cand_lo[c]:
                continue
            # latest restart position p with cand_lo <= p < cand_hi (L counts as one)
            e = cand_hi[c]
            if e > L and cand_lo[c] <= L:
                best = max(best, L)
                continue
            k = np.searchsorted(restarts, e) - 1
            if k >= 0 and restarts[k] >= cand_lo[c]:
                best = max(best, restarts[k])
        if best >= 0:
            return best
    return -1


@njit(cache=True, nogil=True)
def _plan(vertex, code, win, ccw, start, j, off, lo, hi, restarts):
    """For the re-send at output j: (first and last output of the run of triangles using
    it, the strip's end, where the run goes), or a0 = -1 when it cannot move."""
    L = vertex.shape[0]
    s0 = start[j]
    k = np.searchsorted(restarts, j, side="right")
    s1 = restarts[k] if k < restarts.shape[0] else L
    a0 = max(j, s0 + 2)
    if a0 >= s1 or (win[a0, 0] != j and win[a0, 1] != j and win[a0, 2] != j):
        return -1, -1, -1, -1
    a1 = a0
    while a1 + 1 < s1 and (win[a1 + 1, 0] == j or win[a1 + 1, 1] == j or win[a1 + 1, 2] == j):
        a1 += 1
    vs = np.empty(3 + a1 - a0, np.int64)
    nv = 0
    for i in range(a0, a1 + 1):
        for q in range(3):
            x = vertex[win[i, q]]
            seen = False
            for r in range(nv):
                if vs[r] == x:
                    seen = True
            if not seen:
                vs[nv] = x
                nv += 1
    p = _fit(vs, nv, off, lo, hi, restarts, s0, s1, L)
    if p < 0:
        return -1, -1, -1, -1
    return a0, a1, s1, p


@njit(cache=True, nogil=True)
def _splice(vertex, code, win, ccw, start, j, a0, a1, s1, p):
    """The sequence with the run a0..a1 cut from its strip and put before output p."""
    L = vertex.shape[0]
    s0 = start[j]
    out_v = np.empty(L + 6, np.int32)
    out_c = np.empty(L + 6, np.int32)
    m = 0
    # the run as a strip of its own: restart on its first window, then its codes
    run_v = np.empty(a1 - a0 + 3, np.int32)
    run_c = np.empty(a1 - a0 + 3, np.int32)
    for q in range(3):
        run_v[q] = vertex[win[a0, q]]
        run_c[q] = (1 if ccw[a0] else 0) if q == 0 else 3
    for i in range(a0 + 1, a1 + 1):
        run_v[i - a0 + 2] = vertex[i]
        run_c[i - a0 + 2] = code[i]
    for i in range(L + 1):
        if i == p:
            for q in range(run_v.shape[0]):
                out_v[m] = run_v[q]
                out_c[m] = run_c[q]
                m += 1
        if i == L:
            break
        if i < s0 or i >= s1:
            out_v[m] = vertex[i]
            out_c[m] = code[i]
            m += 1
        elif i < a0:
            if a0 > s0 + 2:             # the prefix has triangles of its own
                out_v[m] = vertex[i]
                out_c[m] = code[i]
                m += 1
        elif i == a1 + 1:
            # the rest of the strip resumes by a restart on its window
            for q in range(3):
                out_v[m] = vertex[win[i, q]]
                out_c[m] = (1 if ccw[i] else 0) if q == 0 else 3
                m += 1
        elif i > a1 + 1:
            out_v[m] = vertex[i]
            out_c[m] = code[i]
            m += 1
    return out_v[:m].copy(), out_c[:m].copy()


@entry
@njit(cache=True, nogil=True)
def repair_candidates(vertex, code, is_ref, push, n, first, phase):
    """The re-sends at or after output `first` of `phase` that can move: rows of (j, a0, a1,
    s1, p).  Phase 0: the re-send's push feeds no later reference; 1: it does, and a re-send
    within the next 16 pushes missed the buffer by one push made before it (without this
    push it would be a reference: such a move can gain); 2: the other re-sends."""
    L = vertex.shape[0]
    win, ccw, start = _windows(code)
    off, lo, hi = _buffered_spans(vertex, push, n)
    restarts = np.flatnonzero(code <= 1)
    # a push whose vertex's next output is a reference (to that push)
    feeds = np.zeros(L, np.bool_)
    last = np.full(n, -1, np.int64)
    for i in range(L - 1, -1, -1):
        nx = last[vertex[i]]
        feeds[i] = push[i] and nx >= 0 and is_ref[nx]
        last[vertex[i]] = i
    # the re-sends one push fewer before them would have made references: where their
    # vertex was pushed (else -1)
    near = np.full(L, -1, np.int64)
    pushed_at = np.full(n, -1, np.int64)
    pushed_pos = np.full(n, -1, np.int64)
    npush = 0
    for i in range(L):
        v = vertex[i]
        if not is_ref[i]:
            if pushed_at[v] >= 0 and npush - 1 - pushed_at[v] == BUFFER_SIZE:
                near[i] = pushed_pos[v]
            if push[i]:
                pushed_at[v] = npush
                pushed_pos[v] = i
                npush += 1
    sent = np.zeros(n, np.bool_)
    plans = np.empty((L, 5), np.int64)
    count = 0
    for j in range(L):
        if is_ref[j]:
            continue
        if sent[vertex[j]] and j >= first and feeds[j] == (phase > 0):
            if phase > 0:
                rescue = False
                pushes = 0
                for r in range(j + 1, L):
                    if near[r] >= 0 and near[r] < j:
                        rescue = True
                        break
                    if push[r]:
                        pushes += 1
                        if pushes > BUFFER_SIZE:
                            break
                if rescue != (phase == 1):
                    continue
            a0, a1, s1, p = _plan(vertex, code, win, ccw, start, j, off, lo, hi, restarts)
            if a0 >= 0:
                plans[count, 0] = j
                plans[count, 1] = a0
                plans[count, 2] = a1
                plans[count, 3] = s1
                plans[count, 4] = p
                count += 1
        sent[vertex[j]] = True
    return plans[:count].copy()


@entry
@njit(cache=True, nogil=True)
def apply_plan(vertex, code, j, a0, a1, s1, p):
    """`_splice` for one row of `repair_candidates` (recomputing the windows)."""
    win, ccw, start = _windows(code)
    return _splice(vertex, code, win, ccw, start, j, a0, a1, s1, p)


def repair(vertex: np.ndarray, code: np.ndarray, n_vertices: int, is_ref, ref_index, push):
    """The repair pass over a finished sequence and its buffer use (`build_mesh`'s output):
    returns ``(vertex, code, is_ref, ref_index, push)`` as `build_mesh` does.

    Each move tried costs two passes over the sequence, so at most REPAIR_WORK // length
    are tried, in the phases of `repair_candidates` (the last at most LAST_PHASE_WORK //
    length: about one in 15-150 of its moves saves a send)."""
    n = np.int32(n_vertices)
    sends = int((~is_ref).sum())
    tries = REPAIR_WORK // max(len(vertex), 1)
    for phase in range(3):
        first = 0
        changed = True
        if phase == 2:
            tries = min(tries, LAST_PHASE_WORK // max(len(vertex), 1))
        while changed and tries > 0:
            plans = repair_candidates(vertex, code, is_ref, push, n, np.int64(first), np.int64(phase))
            changed = False
            for j, a0, a1, s1, p in plans[:tries].tolist():
                tries -= 1
                v2, c2 = apply_plan(vertex, code, np.int64(j), np.int64(a0), np.int64(a1), np.int64(s1),
                                    np.int64(p))
                r2, i2, p2 = assign_buffer(v2, n)
                s2 = int((~r2).sum())
                if s2 < sends and SEND_BITS * s2 + REF_BITS * (len(v2) - s2) < \
                        SEND_BITS * sends + REF_BITS * (len(vertex) - sends):
                    vertex, code, is_ref, ref_index, push, sends = v2, c2, r2, i2, p2, s2
                    first = max(0, j - RESCAN_BACK)
                    changed = True
                    break
    return vertex, code, is_ref, ref_index, push
