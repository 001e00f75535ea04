"""The row walk of the generalized-mesh builder (spec 12.3, 12.4; compressed-geometry.md
sections 9-10): Deering's rows as wide as the mesh buffer, each re-using the one before from
it, with rungs, leftovers and row trials -- items 1-6 of `meshbuilder`'s docstring, which
also says what it measures and when the other walks are tried.

`_row_walk(tris, n, row_cap)` returns the output vertex sequence and replacement codes;
`meshbuilder_buffer.assign_buffer` then decides push bits and references.
"""

from __future__ import annotations

import numpy as np

from .aot import entry, njit
from .meshbuilder_buffer import NEVER
from .meshbuilder_graph import _counting_order, _edge_adjacency, _edge_slot, _incidence, _levels

# The fan search and the rung's ascent look at this many triangles of a vertex at most.
MAX_FAN_SEARCH = 32
MAX_RUNG_SCAN = 64
# Each row is run with the caps row_cap - ROW_TRIES on its new vertices, in this order (the
# last run is kept as it is when it is the best: on icosphere-7 row_cap - 1 is, in 63 % of
# the rows), and the run of fewest estimated bits per triangle is kept: SEND_BITS per sent
# vertex (about 51 at 16-bit positions, 36 at 11), REF_BITS per mesh buffer reference
# (001 iiii r and a body bit), SEND_BITS for each P vertex the row leaves open (a later
# re-send).  When the best of these runs is estimated above SWAP_GATE bits per triangle,
# the caps are run again in a second round that varies the strip's shape: the code
# preference swapped (code 2 first where it was 3, and back) and a triangle the scan has
# passed taken when it adds no vertex (instead of an ear and a resume, 5 references).
# Regular rows (icosphere-7's: 34-35) are near the floor and skip it; on the irregular
# meshes it is cheaper in some rows (bits per triangle bunny 33.16 -> 33.11, fandisk
# 34.80 -> 34.69, rocker-arm 37.57 -> 37.05; the swap alone 33.13, 34.75, 37.35).
ROW_TRIES = (0, 2, 1)
SWAP_GATE = 35.0
# Trials pay only where other runs win: the share of recent trials they won (an average
# decaying by TRIAL_DECAY per trial); under TRIAL_PAYS only every TRIAL_SPARSE-th row is tried.
TRIAL_DECAY = 1.0 / 16.0
TRIAL_PAYS = 0.1
TRIAL_SPARSE = 8
SEND_BITS = 51
REF_BITS = 9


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
def _first_open(v, vptr, off, lst, done):
    """An open triangle of v, or -1; amortized O(1): the pointer only moves on."""
    j = vptr[v]
    end = off[v + 1]
    while j < end and done[lst[j]]:
        j += 1
    vptr[v] = j
    return lst[j] if j < end else -1


@njit(cache=True, nogil=True)
def _open_logged(v, vptr, off, lst, done, logging, vstamp, stampv, plog, npl):
    """`_first_open`, logging v's fan pointer (once per run) when `logging`."""
    old = vptr[v]
    t = _first_open(v, vptr, off, lst, done)
    if logging and vptr[v] != old and vstamp[v] != stampv:
        vstamp[v] = stampv
        plog[npl, 0] = v
        plog[npl, 1] = old
        npl += 1
    return t, npl


@njit(cache=True, nogil=True)
def _count_open(rowlist, lo, hi, vptr, off, lst, done, vstamp, stampv, plog, npl):
    """How many of rowlist[lo:hi] still have an open triangle (a row on trial leaves them
    open: each costs a later re-send), and the undo log's new length."""
    count = 0
    for i in range(lo, hi):
        t, npl = _open_logged(rowlist[i], vptr, off, lst, done, True, vstamp, stampv, plog, npl)
        if t >= 0:
            count += 1
    return count, npl


@njit(cache=True, nogil=True)
def _ahead(tris, t, rowid, pidx, cur_row, pscan):
    """Whether triangle t touches the previous row at or beyond the scan position (rows never turn back)."""
    for k in range(3):
        u = tris[t, k]
        if rowid[u] == cur_row - 1 and pidx[u] >= pscan:
            return True
    return False


@entry
@njit(cache=True, nogil=True)
def _row_walk(tris, n, row_cap):
    """Pass 1: the generalized strip sequence (vertex, replacement code), row by row.

    P is the previous row (``rowid == cur_row - 1``, in send order, ``pidx`` its
    position in `rowlist`), Q the row being built (``rowid == cur_row``).

    Each row is run with up to three caps on its new vertices (row_cap - ROW_TRIES)
    and the run of fewest estimated bits per triangle is kept (`_run_cost`).  A run on trial logs what it changes (triangles done, vertices
    joined, fan pointers moved), so the walk can go back to the row's start
    (``ck``); the first run is kept at once when it leaves no P vertex open, the
    last one when it is the best.  A row whose best run costs more than SWAP_GATE is
    run again with each cap in the second round (``alt``: code preference swapped,
    passed triangles taken when they add no vertex), so a row is run at most seven
    times (four on icosphere-7's regular rows).
    """
    T = tris.shape[0]
    off, lst = _incidence(tris, n, np.arange(T))
    level, key, nkeys = _levels(tris, n, off, lst)
    order = _counting_order(key, nkeys, np.arange(T))
    adj = _edge_adjacency(tris, n, off, lst)
    vptr = off[:-1].copy()
    done = np.zeros(T, np.bool_)
    rowid = np.full(n, NEVER, np.int64)
    pidx = np.zeros(n, np.int64)
    caps = np.empty(len(ROW_TRIES), np.int64)
    ncaps = 0
    for less in ROW_TRIES:
        if row_cap - less >= 1:
            caps[ncaps] = row_cap - less
            ncaps += 1
    room = 8 * (row_cap + 8)
    rowlist = np.empty(3 * T + 2 * room, np.int64)
    # undo logs of the run on trial: triangles done; vertices joined (vertex, rowid,
    # pidx before); fan pointers moved (vertex, pointer before; once per run: vstamp)
    tlog = np.empty(T, np.int64)
    ntl = 0
    vlog = np.empty((room, 3), np.int64)
    nvl = 0
    plog = np.empty((n + 1, 2), np.int64)
    npl = 0
    vstamp = np.zeros(n, np.int64)
    stampv = 0
    ck = np.zeros(13, np.int64)         # the state at the row's start
    trial = False
    ti = 0
    nruns = 2 * ncaps
    alt = False
    best_i = 0
    best_score = 0.0
    open_cnt = 0
    sent = 0
    pays = 1.0              # how often, lately, a run other than the first won its row
    untried = 0
    cap = row_cap
    end_trial = False
    begin_trial = False
    at_transition = False
    nrow = 0
    out_v = np.empty(3 * T, np.int32)
    out_c = np.empty(3 * T, np.int32)
    nout = 0
    cur_row = 2
    p_is_rung = True
    row_new = 0
    p_start = 0
    p_end = 0
    pscan = 0
    q_start = 0
    left_ptr = 0
    tptr = 0
    remaining = T
    while True:
        if remaining == 0:
            if not trial:
                break
            end_trial = True
        if end_trial:
            end_trial = False
            # ---- a run of the row on trial ended: keep it, or go back to the row's start
            score = _run_cost(sent - ck[12], nout - ck[1], open_cnt, ck[11] - remaining)
            if ti == 0 or score < best_score:
                best_score = score
                best_i = ti
            if ti == ncaps - 1 and best_score <= SWAP_GATE:
                nruns = ncaps
            if (ti == 0 and open_cnt == 0) or (ti == nruns - 1 and best_i == ti):
                if ti > 0:
                    pays += (1.0 - pays) * TRIAL_DECAY
                trial = False
                begin_trial = at_transition
            else:
                for i in range(ntl - 1, -1, -1):
                    done[tlog[i]] = False
                for i in range(nvl - 1, -1, -1):
                    rowid[vlog[i, 0]] = vlog[i, 1]
                    pidx[vlog[i, 0]] = vlog[i, 2]
                for i in range(npl):
                    vptr[plog[i, 0]] = plog[i, 1]
                nrow = ck[0]
                nout = ck[1]
                cur_row = ck[2]
                p_is_rung = ck[3] != 0
                row_new = ck[4]
                p_start = ck[5]
                p_end = ck[6]
                pscan = ck[7]
                q_start = ck[8]
                left_ptr = ck[9]
                tptr = ck[10]
                remaining = ck[11]
                sent = ck[12]
                ntl = 0
                nvl = 0
                npl = 0
                stampv += 1
                open_cnt = 0
                ti += 1
                if ti < nruns:
                    cap = caps[ti % ncaps]
                    alt = ti >= ncaps
                else:
                    cap = caps[best_i % ncaps]
                    alt = best_i >= ncaps
                    trial = False
                    pays += ((1.0 if best_i > 0 else 0.0) - pays) * TRIAL_DECAY
            at_transition = False
            if not begin_trial:
                continue
        if not trial and nrow + room > rowlist.shape[0]:
            # only P and Q are read again: move them to the front (not while a row is
            # on trial: going back restores positions in `rowlist`)
            shift = p_start
            for i in range(p_start, nrow):
                rowlist[i - shift] = rowlist[i]
                pidx[rowlist[i]] -= shift
            nrow -= shift
            p_start -= shift
            p_end -= shift
            pscan -= shift
            q_start -= shift
            left_ptr = max(left_ptr - shift, 0)
        if begin_trial:
            # ---- a row begins: put it on trial
            begin_trial = False
            ck[0] = nrow
            ck[1] = nout
            ck[2] = cur_row
            ck[3] = 1 if p_is_rung else 0
            ck[4] = row_new
            ck[5] = p_start
            ck[6] = p_end
            ck[7] = pscan
            ck[8] = q_start
            ck[9] = left_ptr
            ck[10] = tptr
            ck[11] = remaining
            ck[12] = sent
            # rows where other runs rarely win (a regular mesh's) go on trial one in TRIAL_SPARSE
            untried += 1
            trial = ncaps > 1 and (pays >= TRIAL_PAYS or untried >= TRIAL_SPARSE)
            if trial:
                untried = 0
            ti = 0
            nruns = 2 * ncaps
            alt = False
            cap = caps[0]
            ntl = 0
            nvl = 0
            npl = 0
            stampv += 1
            open_cnt = 0
        # ---- triangles the scan has passed whose corners are all in P or Q: now or never
        nout, k, ntl = _emit_leftovers(tris, rowlist, left_ptr, pscan, rowid, pidx, cur_row, off,
                                       lst, vptr, done, out_v, out_c, nout, tlog, ntl, trial)
        remaining -= k
        left_ptr = max(left_ptr, pscan)
        if remaining == 0:
            continue
        # ---- where the next strip starts: the next P vertex (from the scan position on)
        # with an open triangle, else the Q just built becomes P, else a new rung
        start_v = -1
        start_t = -1
        while start_v < 0:
            if row_new >= cap:
                pscan = p_end       # the row is as long as the buffer allows
            while pscan < p_end:
                v = rowlist[pscan]
                t, npl = _open_logged(v, vptr, off, lst, done, trial, vstamp, stampv, plog, npl)
                if t >= 0:
                    start_v = v
                    start_t = t
                    break
                pscan += 1
            if start_v >= 0:
                break
            if nrow > q_start:          # the row just built becomes P
                nout, k, ntl = _emit_leftovers(tris, rowlist, left_ptr, p_end, rowid, pidx, cur_row,
                                               off, lst, vptr, done, out_v, out_c, nout, tlog, ntl,
                                               trial)
                remaining -= k
                if trial:
                    k, npl = _count_open(rowlist, p_start, p_end, vptr, off, lst, done, vstamp,
                                         stampv, plog, npl)
                    open_cnt += k
                left_ptr = q_start
                p_start = q_start
                p_end = nrow
                pscan = p_start
                q_start = nrow
                cur_row += 1
                p_is_rung = False
                row_new = 0
                if remaining > 0:
                    if trial:
                        end_trial = True
                        at_transition = True
                    else:
                        begin_trial = True
                    break
                continue
            if remaining == 0:
                break
            if trial:
                # a rung ends the row on trial
                k, npl = _count_open(rowlist, p_start, p_end, vptr, off, lst, done, vstamp,
                                     stampv, plog, npl)
                open_cnt += k
                end_trial = True
                break
            cap = row_cap
            alt = False
            # a new rung: from the lowest vertex of the lowest open triangle, steepest
            # ascent of level, as long as a row can use it
            while done[order[tptr]]:
                tptr += 1
            t0 = order[tptr]
            r = tris[t0, 0]
            for k in range(1, 3):
                if level[tris[t0, k]] < level[r]:
                    r = tris[t0, k]
            cur_row += 2
            p_is_rung = True
            row_new = 0
            p_start = nrow
            while True:
                rowid[r] = cur_row - 1
                pidx[r] = nrow
                rowlist[nrow] = r
                nrow += 1
                if nrow - p_start > row_cap:
                    break
                nxt = -1
                j = vptr[r]
                scanned = 0
                while j < off[r + 1] and scanned < MAX_RUNG_SCAN and nxt < 0:
                    s = lst[j]
                    j += 1
                    scanned += 1
                    if done[s]:
                        continue
                    for k in range(3):
                        w = tris[s, k]
                        if level[w] == level[r] + 1 and rowid[w] != cur_row - 1:
                            nxt = w
                if nxt < 0:
                    break
                r = nxt
            p_end = nrow
            pscan = p_start
            q_start = nrow
            left_ptr = p_start
        if start_v < 0:
            continue
        # ---- the inner end of start_v's open fan: walk around it while the next triangle is open
        p = start_v
        best_key = 1 << 62
        t = start_t
        y = -1
        z = -1
        for d in range(2):
            et = start_t
            w1 = -1
            w2 = -1
            for k in range(3):
                w = tris[et, k]
                if w != p:
                    if w1 < 0:
                        w1 = w
                    else:
                        w2 = w
            ey, ez = (w1, w2) if d == 0 else (w2, w1)
            for _ in range(MAX_FAN_SEARCH):
                s = adj[et, _edge_slot(tris, et, p, ey)]
                if s < 0 or done[s] or s == start_t:
                    break
                w = _third(tris, s, p, ey)
                et = s
                ez = ey
                ey = w
            outer = rowid[ey] == cur_row - 1 and pidx[ey] > pidx[p]
            k2 = (1 << 40) if outer else level[ey]
            if k2 < best_key:
                best_key = k2
                t = et
                y = ey
                z = ez
        # ---- restart with (a, b, c): a is left behind, the strip leaves through edge (b, c);
        # first choice a = y (fan on around p), else whichever edge leads on
        a, b, c = y, z, p
        for choice in range(3):
            ca = y if choice == 0 else (z if choice == 1 else p)
            cb = z if ca != z else y
            cc = p if ca != p else y
            s = adj[t, _edge_slot(tris, t, cb, cc)]
            if s < 0 or s == t or done[s]:
                continue
            if not _ahead(tris, s, rowid, pidx, cur_row, pscan):
                continue
            x = _third(tris, s, cb, cc)
            if rowid[x] != cur_row - 1 and rowid[x] != cur_row and row_new >= cap:
                continue
            a, b, c = ca, cb, cc
            break
        # a buffered vertex first: a sent one is then coded relative to its neighbour,
        # not to where the last strip ended (about 14 edges away at a row's start)
        if rowid[a] != cur_row - 1 and rowid[b] == cur_row - 1:
            a, b = b, a         # the strip leaves (b, c) by code 2, same window
        elif rowid[a] != cur_row - 1 and rowid[a] != cur_row and rowid[c] == cur_row - 1:
            a, b, c = c, a, b   # (c, a, b): code 2 keeps the edge (b, c) too
        kk = 0
        for k in range(3):
            if tris[t, k] == a:
                kk = k
        ccw = tris[t, (kk + 1) % 3] == b
        done[t] = True
        if trial:
            tlog[ntl] = t
            ntl += 1
        remaining -= 1
        for i in range(3):
            v = (a, b, c)[i]
            out_v[nout] = v
            out_c[nout] = (1 if ccw else 0) if i == 0 else 3
            nout += 1
            if trial:
                vlog[nvl, 0] = v
                vlog[nvl, 1] = rowid[v]
                vlog[nvl, 2] = pidx[v]
            nrow, joined = _join_row(v, rowid, pidx, rowlist, nrow, cur_row)
            nvl += joined if trial else 0
            row_new += joined
            sent += joined
        o, m, nn = a, b, c
        cur = t
        resume = False
        # ---- the strip: fan around the P vertex of the rung edge, move on when its fan ends
        while True:
            best_t = -1
            best_x = -1
            best_code = 0
            n_is_p = rowid[nn] == cur_row - 1
            for attempt in range(2):
                # preferred first: toward the vertex of the other class (m on a tie)
                m_other = (rowid[m] == cur_row - 1) != n_is_p
                o_other = (rowid[o] == cur_row - 1) != n_is_p
                first = 3 if (m_other or not o_other) else 2
                if alt:
                    first = 5 - first       # a row's second round of runs
                code = first if attempt == 0 else 5 - first
                w = m if code == 3 else o
                s = adj[cur, _edge_slot(tris, cur, w, nn)]
                if s < 0 or done[s]:
                    continue
                if code == 3:
                    pa, pb = (m, nn) if not ccw else (nn, m)
                else:
                    pa, pb = (o, nn) if ccw else (nn, o)
                if not _orientation_ok(tris, s, pa, pb):
                    continue
                x = _third(tris, s, w, nn)
                if not _ahead(tris, s, rowid, pidx, cur_row, pscan) and not (
                        alt and (rowid[x] == cur_row - 1 or rowid[x] == cur_row)):
                    continue        # passed: in the second round taken if it adds no vertex
                if rowid[x] != cur_row - 1 and rowid[x] != cur_row:
                    if row_new >= cap:
                        continue
                if best_t >= 0:
                    # the preferred step would send a vertex: this one moves on along P instead
                    if rowid[x] == cur_row - 1:
                        best_t = s
                        best_x = x
                        best_code = code
                    break
                best_t = s
                best_x = x
                best_code = code
                if p_is_rung or rowid[x] == cur_row - 1 or rowid[x] == cur_row:
                    break
            if best_t < 0:
                break
            done[best_t] = True
            if trial:
                tlog[ntl] = best_t
                ntl += 1
            remaining -= 1
            if resume:
                # leftovers came in between: restart on the strip's edge (two references)
                w = m if best_code == 3 else o
                ccw = _orientation_ok(tris, best_t, w, nn)
                out_v[nout] = w
                out_c[nout] = 1 if ccw else 0
                out_v[nout + 1] = nn
                out_c[nout + 1] = 3
                nout += 2
                o, m, nn = w, nn, best_x
                best_code = 3
                resume = False
            elif best_code == 3:
                o, m, nn = m, nn, best_x
                ccw = not ccw
            else:
                m, nn = nn, best_x
            cur = best_t
            for k in range(3):
                w = tris[best_t, k]
                if rowid[w] == cur_row - 1 and pidx[w] > pscan:
                    pscan = pidx[w]
            # (the rung's output above, written out again: as one helper for both, returning
            # its four counters, the walk took 30 % longer on icosphere-7, 77 -> 104 ms)
            out_v[nout] = best_x
            out_c[nout] = best_code
            nout += 1
            if trial:
                vlog[nvl, 0] = best_x
                vlog[nvl, 1] = rowid[best_x]
                vlog[nvl, 2] = pidx[best_x]
            nrow, joined = _join_row(best_x, rowid, pidx, rowlist, nrow, cur_row)
            nvl += joined if trial else 0
            row_new += joined
            sent += joined
            if pscan > left_ptr:
                # the P vertices just passed: their leftovers now, while P is still buffered
                nout, k, ntl = _emit_leftovers(tris, rowlist, left_ptr, pscan, rowid, pidx, cur_row,
                                               off, lst, vptr, done, out_v, out_c, nout, tlog,
                                               ntl, trial)
                left_ptr = pscan
                if k > 0:
                    remaining -= k
                    resume = True
                    if remaining == 0:
                        break
    return out_v[:nout].copy(), out_c[:nout].copy()


@njit(cache=True, nogil=True)
def _run_cost(sends, outputs, open_left, triangles):
    """Estimated bits per triangle of a row's run: its sent vertices and references, and
    a later re-send for each P vertex it leaves open (rows never turn back)."""
    return (SEND_BITS * (sends + open_left) + REF_BITS * (outputs - sends)) / max(triangles, 1)


@njit(cache=True, nogil=True)
def _emit_leftovers(tris, rowlist, lo, hi, rowid, pidx, cur_row, off, lst, vptr, done, out_v,
                    out_c, nout, tlog, ntl, logging):
    """Emit, each as its own restart, the open triangles of P vertices ``rowlist[lo:hi]``
    whose three corners are all in P (before ``hi``: the strip may still take the others)
    or Q; returns (nout, how many, ntl: the length of the undo log `tlog` of triangles
    done, appended to when `logging`).

    Rows never turn back, so such a triangle (an ear where P bends, a corner the
    strip could not turn into) would otherwise wait for a later band, which
    re-sends its corners; now they are all still buffered: three references.
    """
    k = 0
    for i in range(lo, hi):
        v = rowlist[i]
        j = vptr[v]
        end = min(off[v + 1], j + MAX_FAN_SEARCH)
        while j < end:
            s = lst[j]
            j += 1
            if done[s]:
                continue
            recent = True
            for q in range(3):
                u = tris[s, q]
                r = rowid[u]
                if (r != cur_row and r != cur_row - 1) or (r == cur_row - 1 and pidx[u] >= hi):
                    recent = False
            if not recent:
                continue
            done[s] = True
            if logging:
                tlog[ntl] = s
                ntl += 1
            k += 1
            for q in range(3):
                out_v[nout] = tris[s, q]
                out_c[nout] = 1 if q == 0 else 3     # restart in the triangle's own order
                nout += 1
    return nout, k, ntl


@njit(cache=True, nogil=True)
def _join_row(v, rowid, pidx, rowlist, nrow, cur_row):
    """`v` joins the row being built unless it is in it or in the previous row:
    (the row's new length, 1 if it joined)."""
    if rowid[v] != cur_row - 1 and rowid[v] != cur_row:
        rowid[v] = cur_row
        pidx[v] = nrow
        rowlist[nrow] = v
        return nrow + 1, 1
    return nrow, 0


