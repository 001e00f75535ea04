"""The generalized triangle mesh builder (spec 12.3, 12.4; compressed-geometry.md sections 9-10).

Turns indexed triangles into the vertex sequence of a generalized triangle
mesh: per output vertex a replacement code (0 restart cw, 1 restart ccw,
2 replace middle, 3 replace oldest), whether it is sent (VERTEX) or re-used
from the 16-entry mesh buffer (MESH_BUFFER_REFERENCE, with its index, 0 =
newest push) and whether a sent vertex is pushed.

Why it compresses: a sent vertex costs ~40-60 bits, a reference ~9, so each
vertex should be sent once and still be in the buffer when its other
triangles come.  The walk (`meshbuilder_rows._row_walk`) is Deering's row scheme (Deering 1995,
"Geometry Compression", section 4: rows as wide as the mesh buffer, each
re-using the one before from the buffer; Chow 1997, "Optimized geometry
compression for real-time rendering", meshification):

1. Levels: per connected component, breadth-first levels from a peripheral
   vertex (far end of a double BFS); triangles are visited by lowest level.
2. Rows: a row is one generalized strip between the previous row P (in the
   buffer: references) and the new row Q (sent and pushed).  It fans around a
   P vertex while the next fan triangle is open, then moves on to the next P
   vertex -- code 2 and 3 steps as the fan requires, each triangle with its
   own orientation (a step is taken only when the strip reproduces it).  When
   both steps are open and the preferred one (toward the vertex of the other
   class) would send a vertex while the other moves on along P, the strip moves
   on along P, so Q does not run ahead of P (whose later vertices would leave
   the buffer or be left for a later band): bunny 0.578 -> 0.573 vertex commands
   per triangle, horse 0.578 -> 0.573, fandisk 0.575 -> 0.571.  Not in the row
   after a rung: on icosphere-7 the rule fires only in the first row, which moves
   the whole spiral (0.5430 -> 0.5437).  Rows never turn back along P, and the
   next row starts again at the inner end of the Q just built, so a vertex waits
   about |Q| pushes before the next row references it; a row ends at most at
   `row_limit` (14) new vertices, which keeps that wait inside the 16 entries.  So the rows sweep a band as wide as the buffer
   allows, and the band's far border is wherever its rows end (fixed bands of
   BFS levels, as first tried, sent 2-3 % more vertices).
3. Rungs: when P has nothing open (the sweep came round, a dead end, a pinch,
   a band done), a rung -- a path of steepest level ascent from the lowest open
   triangle -- plays P for the first row of the next band.  On a regular
   closed mesh the rows never run out: they form one spiral from the seed
   (icosphere-7: two rungs, the seed's included; bunny: 16 for 69,451
   triangles).
4. Leftovers: a triangle the scan has passed whose three corners are all in P
   or Q (an ear where P bends, a corner the strip could not turn into) is
   emitted at once as its own restart, while its corners are buffered; left
   for a later band, it cost up to three re-sends (rocker-arm 0.679 -> 0.663
   vertex commands per triangle, horse 0.598 -> 0.595, fandisk 0.592 -> 0.588).
   "At once" is inside the strip, as soon as it passes the P vertex: the strip
   then resumes by a restart on its current edge (two references).  Emitted only
   where the strip ended or at the row's end, the early P corners had aged out
   of the buffer (bunny 0.590 -> 0.578, horse 0.595 -> 0.578, fandisk 0.588 ->
   0.575, rocker-arm 0.663 -> 0.636; icosphere-7 has no leftovers).
5. Row trials: each row is run with caps of 14, 12 and 13 new vertices and
   the run of fewest estimated bits per triangle is kept, a P vertex it leaves
   open counted as a later re-send (bunny 0.573 -> 0.564 vertex commands per
   triangle, 33.57 -> 33.16 bits; horse 31.41 -> 31.13; fandisk 35.11 -> 34.80).
   A row whose best run is estimated above SWAP_GATE bits per triangle is run
   with the three caps again, the strip's code preference swapped and a passed
   triangle taken when it adds no vertex (bunny 33.11, horse 30.96, fandisk
   34.69, rocker-arm 37.05; icosphere-7 unchanged).
   A run on trial keeps undo logs, so the walk goes back to the row's start.
6. Restarts put a buffered corner first, so a sent one is coded relative to a
   neighbour, not to where the last strip ended (bunny 33.96 -> 33.57 bits per
   triangle at 16-bit positions).
7. Buffer: pass 2 (`assign_buffer`) decides push bits and references from the
   known future of each vertex: a vertex is pushed only when its next use is
   then a buffer reference.
8. Mirror: where the walk sends more than MIRROR_TRY vertices per triangle, the
   walk of the mirror image (`mirror_walk`, the helix turning the other way) is
   run too and kept when clearly cheaper (fandisk 0.5632 -> 0.5621 vertex
   commands per triangle, 34.69 -> 34.52 bits; rocker-arm 0.6034 -> 0.5988).
9. Repair (`meshbuilder_repair`): on such meshes of at most REPAIR_MAX_TRIANGLES,
   the triangles of a re-sent vertex are moved, as a strip of references, to where
   their corners are all buffered, when that sends fewer vertices (1002_tray_bottom
   0.6241 -> 0.6215, pirate 0.6283 -> 0.6265).
10. Rollouts (`meshbuilder_rollout`): where the repaired walk still re-sends more than
   ROLLOUT_RESENDS vertices per triangle on a mesh of at most ROLLOUT_MAX_TRIANGLES, the greedy
   walk is run once more with each strip end and start chosen by short rollouts, repaired,
   and kept when its bit estimate is lower (1002_tray_bottom 0.6215 -> 0.5814, ADIS16480
   0.6179 -> 0.5697, pirate 0.6265 -> 0.6068).

Every per-vertex search advances a pointer or is bounded (MAX_FAN_SEARCH,
MAX_RUNG_SCAN), a row runs at most seven times, and edge adjacency is linear for
any valence, so the walk is linear in the number of triangles.  Non-manifold
edges are treated as borders; inconsistent orientation and isolated or duplicate triangles end a strip (a
restart), so every triangle comes out exactly once with its own orientation.

Measured (docs/encoder.md, 16-bit positions): 0.543 vertex commands per
triangle on icosphere-7, 0.563-0.564 on the scanned meshes (bunny, horse, fandisk).  On
CAD meshes (long thin fans, few BFS levels) rows are short, so there, and only
on meshes of bounded size and valence, the older greedy walk
(`meshbuilder_greedy`) is tried too and the cheaper sequence kept, and on small ones
its rollout version (item 10: 0.570-0.581 on the CAD parts).  Triangles
with a repeated index are dropped by the caller (`drop_degenerate`).
"""

from __future__ import annotations

import numpy as np

from .meshbuilder_buffer import assign_buffer
from .meshbuilder_rows import REF_BITS, SEND_BITS, _row_walk

# The greedy walk is tried when the row walk sends more than GREEDY_TRY vertices per
# triangle (scanned and sphere meshes: 0.54-0.60, CAD meshes 0.68-0.79), on meshes of at
# most GREEDY_MAX_TRIANGLES triangles whose vertices have at most GREEDY_MAX_VALENCE
# triangles each (its restart search is quadratic in the valence).  The cheaper sequence
# wins, by SEND_COST references per sent vertex; the greedy walk also when it is within
# GREEDY_MARGIN (rocker-arm: row walk 0.679 vertex commands per triangle, greedy 0.682,
# but the greedy sequence is 1.4 % smaller: shorter position deltas).
GREEDY_TRY = 0.64
# The row walk's mirror image (`mirror_walk`) is run too when the row walk sends more than
# MIRROR_TRY vertices per triangle (not on regular meshes, icosphere-7: 0.543, whose walk
# time is the encode's) and kept when its estimated bits (SEND_BITS, REF_BITS) are fewer
# by more than the estimate's own error, MIRROR_MARGIN (the streams' real sizes differ
# from it by up to ~0.05 bits per triangle: horse's mirror is 0.01 under by the estimate
# and 0.05 over in the stream).
MIRROR_TRY = 0.55
MIRROR_MARGIN = 0.999
GREEDY_MAX_TRIANGLES = 400_000
GREEDY_MAX_VALENCE = 64
SEND_COST = 5
GREEDY_MARGIN = 1.01
# The greedy walk runs a second time with fans around vertices of at least HUB_FAN triangles
# exempt from its row ends (`greedy_walk`'s fan_valence), and the cheaper run is kept: CAD
# meshes have hubs of 10-54 triangles re-sent 1.3-5 times each (about half their re-sends);
# ADIS16480 0.6327 -> 0.6196 vertex commands per triangle, 1002_tray_bottom keeps the first
# run (0.6376 with the exemption).  HUB_FAN 8: ADIS16480 0.6260; 12: 0.6196; 16: 0.6337.
# (ADIS16480's hubs are re-sent about as often as before: the finished fans change where
# the rows run, and its valence 5-6 vertices are re-sent less.)
HUB_FAN = 10
# The repair pass (`meshbuilder_repair`: the triangles of a re-sent vertex moved to where
# their corners are buffered) runs on meshes of at most REPAIR_MAX_TRIANGLES triangles
# that send more than MIRROR_TRY vertices per triangle (it recounts the whole sequence for
# each move it tries).
REPAIR_MAX_TRIANGLES = 50_000
# The rollout walk (`meshbuilder_rollout`: the greedy walk's strip ends and starts chosen by
# rollouts, about 0.1 ms per triangle, so at most about 2 s) runs on meshes of at most
# ROLLOUT_MAX_TRIANGLES triangles whose repaired walk still re-sends more than
# ROLLOUT_RESENDS vertices per triangle (sends beyond one per vertex the triangles use: the
# CAD parts 0.13 and 0.12, pirate 0.096; not rocker-arm, 20,088 triangles, where it would
# send 0.5992 vertices per triangle against 0.5985, 36.64 bits per triangle against 36.82,
# in 2.4 s instead of 0.07 s; fandisk 0.586 against 0.562), and kept when the bit estimate
# is lower.  Re-sends are what it saves: a first gate on sends alone (0.61 per triangle) ran
# it on meshes whose vertices are split by seams, which send many vertices but re-send few,
# for nothing (Duck.glb 0.645 sent, 0.075 re-sent per triangle: 65 -> 738 ms, the same
# stream; all of 24_animation_pointer's walks 0.03 -> 0.65 s, CesiumMilkTruck's 0.03 ->
# 0.32 s).  It is linear in the valence (a 20,000-triangle cylinder with fan caps of
# valence 5,000: 1.8 s, 0.535 vertices per triangle against the row walk's 0.676) except at
# edges of more than two triangles (8,000 triangles on one edge: 118 s), so a mesh with
# such an edge gets it only when its vertices have at most GREEDY_MAX_VALENCE triangles.
ROLLOUT_RESENDS = 0.09
ROLLOUT_MAX_TRIANGLES = 20_000


def drop_degenerate(triangles: np.ndarray) -> tuple[np.ndarray, int]:
    """Triangles without a repeated vertex index, and how many were dropped."""
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    keep = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])
    return np.ascontiguousarray(t[keep], dtype=np.int32), int((~keep).sum())


def build_mesh(triangles: np.ndarray, n_vertices: int, positions: np.ndarray | None = None,
               row_limit: int = 14):
    """Generalized mesh of `triangles` (T,3) over `n_vertices` vertices (no repeated index).

    Returns ``(vertex, code, is_ref, ref_index, push)``, one entry per output
    vertex: the vertex index, the replacement code, whether it is a mesh
    buffer reference, the reference index (0 = newest push) and the push bit
    of a sent vertex.  `row_limit` is the most new vertices a row sends
    (measured on bunny, horse, fandisk and icosphere-7: 14 beats 13 and 15).
    `positions` (optional) only orders the greedy walk's starts (one end of the
    longest axis), when that walk is tried.
    """
    tris = np.ascontiguousarray(triangles, dtype=np.int32).reshape(-1, 3)
    T = tris.shape[0]
    if T == 0:
        z = np.zeros(0, np.int32)
        return z, z.copy(), np.zeros(0, np.bool_), z.copy(), np.zeros(0, np.bool_)
    n = np.int32(n_vertices)
    vertex, code = _row_walk(tris, np.int64(n_vertices), np.int64(row_limit))
    is_ref, ref_index, push = assign_buffer(vertex, n)
    sends = int((~is_ref).sum())
    if sends > MIRROR_TRY * T:
        m_vertex, m_code = mirror_walk(tris, n_vertices, row_limit)
        m_ref, m_index, m_push = assign_buffer(m_vertex, n)
        m_sends = int((~m_ref).sum())
        if SEND_BITS * m_sends + REF_BITS * int(m_ref.sum()) < \
                MIRROR_MARGIN * (SEND_BITS * sends + REF_BITS * int(is_ref.sum())):
            vertex, code, is_ref, ref_index, push = m_vertex, m_code, m_ref, m_index, m_push
            sends = m_sends
    if sends > GREEDY_TRY * T and T <= GREEDY_MAX_TRIANGLES and \
            np.bincount(tris.reshape(-1), minlength=n_vertices).max() <= GREEDY_MAX_VALENCE:
        from .meshbuilder_greedy import greedy_walk
        order = _greedy_order(tris, positions, n_vertices)
        gv, gc = greedy_walk(tris, n, order, np.int64(13), np.int64(1 << 30))
        g_ref, g_index, g_push = assign_buffer(gv, n)
        g_sends = int((~g_ref).sum())
        hv, hc = greedy_walk(tris, n, order, np.int64(13), np.int64(HUB_FAN))
        h_ref, h_index, h_push = assign_buffer(hv, n)
        h_sends = int((~h_ref).sum())
        if SEND_COST * h_sends + int(h_ref.sum()) < SEND_COST * g_sends + int(g_ref.sum()):
            gv, gc, g_ref, g_index, g_push, g_sends = hv, hc, h_ref, h_index, h_push, h_sends
        if SEND_COST * g_sends + int(g_ref.sum()) < GREEDY_MARGIN * (SEND_COST * sends + int(is_ref.sum())):
            vertex, code, is_ref, ref_index, push, sends = gv, gc, g_ref, g_index, g_push, g_sends
    if sends > MIRROR_TRY * T and T <= REPAIR_MAX_TRIANGLES:
        from .meshbuilder_repair import repair
        vertex, code, is_ref, ref_index, push = repair(vertex, code, n_vertices, is_ref, ref_index, push)
        sends = int((~is_ref).sum())
        valence = np.bincount(tris.reshape(-1), minlength=n_vertices)
        resends = sends - int(np.count_nonzero(valence))     # sends beyond one per vertex used
        if resends > ROLLOUT_RESENDS * T and T <= ROLLOUT_MAX_TRIANGLES and (
                valence.max() <= GREEDY_MAX_VALENCE or not _has_crowded_edge(tris, n_vertices)):
            from .meshbuilder_rollout import ROLLOUT_STARTS, ROLLOUT_TRIANGLES, rollout_walk
            order = _greedy_order(tris, positions, n_vertices)
            rv, rc = rollout_walk(tris, n, order, np.int64(13), np.int64(ROLLOUT_TRIANGLES),
                                  np.int64(ROLLOUT_STARTS))
            r_ref, r_index, r_push = assign_buffer(rv, n)
            rv, rc, r_ref, r_index, r_push = repair(rv, rc, n_vertices, r_ref, r_index, r_push)
            r_sends = int((~r_ref).sum())
            if SEND_BITS * r_sends + REF_BITS * int(r_ref.sum()) < \
                    SEND_BITS * sends + REF_BITS * int(is_ref.sum()):
                vertex, code, is_ref, ref_index, push = rv, rc, r_ref, r_index, r_push
    return vertex, code, is_ref, ref_index, push


def mirror_walk(tris: np.ndarray, n_vertices: int, row_limit: int = 14):
    """The row walk of the mirror image: `_row_walk` over the triangles turned round, each
    restart's orientation code swapped back (0 cw <-> 1 ccw; spec 12.12.2, compressed-
    geometry.md section 10: a strip's later triangles take their orientation from its
    restart), so the same triangles come out, each in its own orientation.

    The walk's choices depend on the orientation (which fan end a strip starts from, which
    step it prefers), so the mirror image sweeps round the seed the other way: a different
    generalized mesh of the same levels.  Vertex commands per triangle (row walk, its
    mirror): horse 0.5624, 0.5620; fandisk 0.5632, 0.5621; bunny 0.5639, 0.5640;
    rocker-arm 0.6034, 0.5988; pirate 0.6283, 0.6301; icosphere-7 0.5434 both.
    """
    t = np.ascontiguousarray(np.asarray(tris, dtype=np.int32)[:, ::-1])
    vertex, code = _row_walk(t, np.int64(n_vertices), np.int64(row_limit))
    restart = code <= 1
    code[restart] = 1 - code[restart]
    return vertex, code


def _has_crowded_edge(tris, n_vertices):
    """Whether some edge has more than two triangles (the rollout walk's only super-linear case)."""
    t = tris.astype(np.int64)
    a = np.concatenate([t[:, 0], t[:, 1], t[:, 2]])
    b = np.concatenate([t[:, 1], t[:, 2], t[:, 0]])
    keys = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    return bool(np.unique(keys, return_counts=True)[1].max() > 2)


def _greedy_order(tris, positions, n_vertices):
    """The greedy walk's start order: by lowest coordinate along the longest axis."""
    if positions is None or len(positions) != n_vertices:
        return np.arange(tris.shape[0], dtype=np.int32)
    p = np.asarray(positions, dtype=np.float64)
    axis = int(np.argmax(p.max(axis=0) - p.min(axis=0)))
    return np.argsort(p[tris, axis].min(axis=1), kind="stable").astype(np.int32)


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

