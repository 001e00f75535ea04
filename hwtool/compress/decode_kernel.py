"""The bit-level decoding loop, compiled with numba (spec 12.9-12.12;
compressed-geometry.md sections 2-10).

`decode_stream` runs the whole command stream in one call and returns integer
arrays only: the decode-order vertex events, the distinct output vertices
(s.15 positions, encoded normals, s.15 colors), and triangle/line/point
indices.  It never raises: a malformed stream stops the loop with an error
code and the bit offset, which `hwtool.compress.decoder` turns into a
FormatError.  Every iteration consumes at least 8 bits, so the loop is bounded
by the stream length.  Python's `decoder` module wraps it; import this module
only from there (numba is heavy).
"""

from __future__ import annotations

import numpy as np

from . import normals as _normals
from . import tables as _tables
from .aot import entry, njit

_apply_set_table = njit(cache=True)(_tables.apply_set_table)
_wrap_relative = njit(cache=True)(_normals.wrap_relative)
_unfold_normal = njit(cache=True)(_normals.unfold_normal)

# error codes (decoder.ERRORS maps them to messages and HwError codes)
OK = 0
E_TRUNCATED = 1
E_BAD_TABLE = 2
E_UNDEFINED_ENTRY = 3
E_BAD_NORMAL = 4
E_SHORT_STRIP = 5
E_BAD_ENTRY = 6
E_EMPTY_SLOT = 7
E_CAPACITY = 8          # output arrays too small: call again with max_events(nbits)
E_SHORT_POSITION = 9    # position subcommand under 3 bits: rep/mbp cannot follow it (Java 3D fails)

# command kinds of the 8-bit header (section 3)
K_VERTEX, K_NORMAL, K_COLOR, K_MESHREF, K_STATE, K_TABLE, K_PASS, K_NOOP, K_EOS, K_SKIP8, K_RESERVED = range(11)

# vertex event kinds
EV_VERTEX = 0
EV_MESHREF = 1

# per-vertex flag bits
VF_TEX = 1


@entry
@njit(cache=True)
def unfold_normals(table, codes):
    """(N, 3) float64 normals of (N, 4) codes (sextant, octant, u, v)."""
    out = np.empty((codes.shape[0], 3), np.float64)
    for i in range(codes.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = _unfold_normal(table, codes[i, 0], codes[i, 1], codes[i, 2], codes[i, 3])
    return out


@njit(cache=True)
def classify(header):
    """Kind of an 8-bit command header, first match wins (section 3)."""
    top = header >> 6
    if top == 1:
        return K_VERTEX
    if top == 3:
        return K_NORMAL
    if top == 2:
        return K_COLOR
    if (header >> 5) == 1:
        return K_MESHREF
    if (header >> 3) == 3:
        return K_STATE
    if (header >> 3) == 2:
        return K_TABLE
    if header == 0x08:
        return K_PASS
    if header == 0x01:
        return K_NOOP
    if header == 0x00:
        return K_EOS
    if header == 0x07:
        return K_SKIP8
    return K_RESERVED


@njit(cache=True)
def _bits(data, pos, n):
    """n (0..32) bits at bit `pos`; `data` is padded with 8 zero bytes past the stream."""
    if n == 0:
        return 0
    b = pos >> 3
    acc = 0
    for k in range(5):
        acc = (acc << 8) | np.int64(data[b + k])
    return (acc >> (40 - (pos & 7) - n)) & ((1 << n) - 1)


@njit(cache=True)
def _sub(data, h6, length, body, off, n):
    """Bits off..off+n of a subcommand string S whose first 6 bits are the
    sub-header `h6` and whose rest starts at bit `body` (section 4)."""
    if n == 0:
        return 0
    if off + n <= 6:
        return (h6 >> (6 - off - n)) & ((1 << n) - 1)
    if off >= 6:
        return _bits(data, body + off - 6, n)
    k = 6 - off
    hi = h6 & ((1 << k) - 1)
    return (hi << (n - k)) | _bits(data, body, n - k)


@njit(cache=True)
def _signed(value, n):
    if n == 0:
        return 0
    sign = 1 << (n - 1)
    return (value ^ sign) - sign


@njit(cache=True)
def _wrap16(value):
    return ((value + 32768) & 0xFFFF) - 32768


@njit(cache=True)
def _entry(tables, table, h6):
    """(status, tag_length, n, shift, absolute) of a table entry; n = component bits."""
    if tables[table, h6, 4] == 0:
        return E_UNDEFINED_ENTRY, 0, 0, 0, 0
    n = tables[table, h6, 1] - tables[table, h6, 2]
    if n < 0:
        return E_BAD_ENTRY, 0, 0, 0, 0
    return OK, tables[table, h6, 0], n, tables[table, h6, 2], tables[table, h6, 3]


def max_events(nbits):
    """No stream of `nbits` bits outputs more vertices (every command has >= 8 bits)."""
    return nbits // 8 + 2


@entry
@njit(cache=True)
def decode_stream(data, nbits, buffer_type, cap_events):
    """Decode `nbits` bits of `data` (uint8, padded with >= 8 zero bytes).

    buffer_type: 0 points, 1 lines, 2 triangles.  Output arrays hold `cap_events`
    vertex events; more stop with E_CAPACITY.  Returns a tuple, see decoder.py.
    """
    ev_bit = np.empty(cap_events, np.int64)
    ev_kind = np.empty(cap_events, np.int8)
    ev_rep = np.empty(cap_events, np.int8)
    ev_aux = np.empty(cap_events, np.int8)      # mbp for vertices, buffer index for references
    ev_vertex = np.empty(cap_events, np.int32)
    vpos = np.empty((cap_events, 3), np.int32)
    vnrm = np.empty((cap_events, 4), np.int32)
    vcol = np.empty((cap_events, 4), np.int32)
    vflag = np.empty(cap_events, np.int8)
    tris = np.empty((cap_events, 3), np.int32)
    tri_mode = np.empty(cap_events, np.int8)    # rnt | rct << 1 | flipped << 2 (decoder.py replicates)
    lines = np.empty((cap_events, 2), np.int32)
    points = np.empty(cap_events, np.int32)
    tables = np.zeros((3, 64, 5), np.int64)
    mb_pos = np.zeros((16, 3), np.int64)
    mb_nrm = np.zeros((16, 4), np.int64)
    mb_col = np.zeros((16, 4), np.int64)
    mb_vertex = np.full(16, -1, np.int64)
    top = 15
    bnv = bcv = cap = rnt = rct = tex = 0
    cx = cy = cz = 0
    sx = oc = nu = nv = 0
    nvalid = 0          # a normal was decoded: before that Java 3D's current normal is (0, 0, 0)
    cr = cg = cb = ca = 0
    normal_seen = color_seen = 0
    cap_seen = tex_seen = color_plain_seen = 0
    normal_override = color_override = 0
    n_ev = n_v = n_tri = n_line = n_pt = 0
    # strip assembly state (section 10)
    sa = sb = sc = -1
    have = 0
    flip = 0
    strip_bit = 0
    line_last = -1
    line_len = 0
    status = OK
    err_bit = 0
    slot = 0
    next_bit = 0
    header = 1          # the implicit first V_NO_OP
    header_bit = -1
    pos = 0
    while pos < nbits:
        kind = classify(header)
        emit = False
        rep = 0
        aux = 0
        ev_at = header_bit
        if kind == K_VERTEX:
            # pieces: position, then normal if bnv, then color if bcv; each piece's
            # body is preceded by the next piece's header (section 2)
            next_len = 6 if (bnv or bcv) else 8
            if pos + next_len > nbits:
                status, err_bit = E_TRUNCATED, pos
                break
            next_header = _bits(data, pos, next_len)
            next_bit = pos
            pos += next_len
            h6 = header & 63
            st, tl, n, sh, ab = _entry(tables, 0, h6)
            if st != OK:
                status, err_bit = st, header_bit
                break
            length = tl + 3 * n
            if length < 3:
                status, err_bit = E_SHORT_POSITION, header_bit
                break
            # a subcommand under 6 bits leaves header bits that start rep/mbp (section 4)
            body_len = 3 + length - 6
            if pos + body_len > nbits:
                status, err_bit = E_TRUNCATED, pos
                break
            if length >= 6:
                rm = _bits(data, pos, 3)
                sbody = pos + 3
            else:
                spare = 6 - length
                rm = ((h6 & ((1 << spare) - 1)) << (3 - spare)) | _bits(data, pos, 3 - spare)
                sbody = pos
            dx = _signed(_sub(data, h6, length, sbody, tl, n), n) << sh
            dy = _signed(_sub(data, h6, length, sbody, tl + n, n), n) << sh
            dz = _signed(_sub(data, h6, length, sbody, tl + 2 * n, n), n) << sh
            pos += body_len
            if ab:
                cx, cy, cz = _wrap16(dx), _wrap16(dy), _wrap16(dz)
            else:
                cx, cy, cz = _wrap16(cx + dx), _wrap16(cy + dy), _wrap16(cz + dz)
            rep = rm >> 1
            mbp = rm & 1
            aux = mbp
            if mbp:
                top = (top + 1) & 15
                mb_pos[top, 0], mb_pos[top, 1], mb_pos[top, 2] = cx, cy, cz
                mb_vertex[top] = -2      # set to the output vertex below
            for piece in range(2):
                if (piece == 0 and not bnv) or (piece == 1 and not bcv):
                    continue
                h6 = next_header
                piece_bit = next_bit
                # what follows this piece: the color sub-header, or the next command
                if piece == 0 and bcv:
                    next_len = 6
                else:
                    next_len = 8
                if pos + next_len > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                next_header = _bits(data, pos, next_len)
                next_bit = pos
                pos += next_len
                if piece == 0:
                    st, tl, n, sh, ab = _entry(tables, 2, h6)
                    if st != OK:
                        status, err_bit = st, piece_bit
                        break
                    length = tl + (6 if ab else 0) + 2 * n
                    body_len = length - 6 if length > 6 else 0
                    if pos + body_len > nbits:
                        status, err_bit = E_TRUNCATED, pos
                        break
                    if ab:
                        so = _sub(data, h6, length, pos, tl, 6)
                        sx, oc = so >> 3, so & 7
                        nu = _sub(data, h6, length, pos, tl + 6, n) << sh
                        nv = _sub(data, h6, length, pos, tl + 6 + n, n) << sh
                        if sx < 6 and nu + nv > 64:
                            status, err_bit = E_BAD_NORMAL, piece_bit
                            break
                    else:
                        du = _signed(_sub(data, h6, length, pos, tl, n), n) << sh
                        dv = _signed(_sub(data, h6, length, pos, tl + n, n), n) << sh
                        ok, sx, oc, nu, nv = _wrap_relative(sx, oc, nu, nv, du, dv)
                        if not ok:
                            status, err_bit = E_BAD_NORMAL, piece_bit
                            break
                    pos += body_len
                    normal_seen = nvalid = 1
                    if mbp:
                        mb_nrm[top, 0], mb_nrm[top, 1], mb_nrm[top, 2], mb_nrm[top, 3] = sx, oc, nu, nv
                else:
                    st, tl, n, sh, ab = _entry(tables, 1, h6)
                    if st != OK:
                        status, err_bit = st, piece_bit
                        break
                    comps = 4 if cap else 3
                    length = tl + comps * n
                    body_len = length - 6 if length > 6 else 0
                    if pos + body_len > nbits:
                        status, err_bit = E_TRUNCATED, pos
                        break
                    d0 = _signed(_sub(data, h6, length, pos, tl, n), n) << sh
                    d1 = _signed(_sub(data, h6, length, pos, tl + n, n), n) << sh
                    d2 = _signed(_sub(data, h6, length, pos, tl + 2 * n, n), n) << sh
                    d3 = _signed(_sub(data, h6, length, pos, tl + 3 * n, n), n) << sh if cap else 0
                    pos += body_len
                    if ab:
                        cr, cg, cb = _wrap16(d0), _wrap16(d1), _wrap16(d2)
                        if cap:
                            ca = _wrap16(d3)
                    else:
                        cr, cg, cb = _wrap16(cr + d0), _wrap16(cg + d1), _wrap16(cb + d2)
                        if cap:
                            ca = _wrap16(ca + d3)
                    color_seen = 1
                    if mbp:
                        mb_col[top, 0], mb_col[top, 1], mb_col[top, 2], mb_col[top, 3] = cr, cg, cb, ca
            if status != OK:
                break
            header = next_header
            header_bit = next_bit
            emit = True
        else:
            if pos + 8 > nbits:
                status, err_bit = E_TRUNCATED, pos
                break
            next_header = _bits(data, pos, 8)
            next_bit = pos
            pos += 8
            if kind == K_NOOP:
                if pos + 5 > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                count = _bits(data, pos, 5)
                if pos + 5 + count > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                pos += 5 + count
            elif kind == K_STATE:
                if pos + 3 > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                b = _bits(data, pos, 3)
                pos += 3
                bnv = header & 1
                rct = (header >> 1) & 1
                rnt = (header >> 2) & 1
                bcv = (b >> 2) & 1
                cap = (b >> 1) & 1
                tex = b & 1
            elif kind == K_TABLE:
                if pos + 15 > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                b = _bits(data, pos, 15)
                pos += 15
                if _apply_set_table(tables, header, b) < 0:
                    status, err_bit = E_BAD_TABLE, header_bit
                    break
            elif kind == K_MESHREF:
                if pos + 1 > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                index = (header >> 1) & 15
                rep = ((header & 1) << 1) | _bits(data, pos, 1)
                pos += 1
                slot = (top - index) & 15
                if mb_vertex[slot] == -1:
                    status, err_bit = E_EMPTY_SLOT, header_bit
                    break
                aux = index
                cx, cy, cz = mb_pos[slot, 0], mb_pos[slot, 1], mb_pos[slot, 2]
                if bnv and not normal_override:
                    sx, oc, nu, nv = mb_nrm[slot, 0], mb_nrm[slot, 1], mb_nrm[slot, 2], mb_nrm[slot, 3]
                    nvalid = 1      # Java 3D decodes the slot's code, (0, 0, 0, 0) if never set
                if bcv and not color_override:
                    cr, cg, cb = mb_col[slot, 0], mb_col[slot, 1], mb_col[slot, 2]
                    if cap:
                        ca = mb_col[slot, 3]
                emit = True
            elif kind == K_NORMAL or kind == K_COLOR:
                # (the same subcommand code as the bundled pieces above, written out: a shared
                # numba helper returning the state as a tuple measured 25% slower overall)
                table = 2 if kind == K_NORMAL else 1
                h6 = header & 63
                st, tl, n, sh, ab = _entry(tables, table, h6)
                if st != OK:
                    status, err_bit = st, header_bit
                    break
                if kind == K_NORMAL:
                    length = tl + (6 if ab else 0) + 2 * n
                else:
                    length = tl + (4 if cap else 3) * n
                body_len = length - 6 if length > 6 else 0
                if pos + body_len > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                if kind == K_NORMAL:
                    if ab:
                        so = _sub(data, h6, length, pos, tl, 6)
                        sx, oc = so >> 3, so & 7
                        nu = _sub(data, h6, length, pos, tl + 6, n) << sh
                        nv = _sub(data, h6, length, pos, tl + 6 + n, n) << sh
                        if sx < 6 and nu + nv > 64:
                            status, err_bit = E_BAD_NORMAL, header_bit
                            break
                    else:
                        du = _signed(_sub(data, h6, length, pos, tl, n), n) << sh
                        dv = _signed(_sub(data, h6, length, pos, tl + n, n), n) << sh
                        ok, sx, oc, nu, nv = _wrap_relative(sx, oc, nu, nv, du, dv)
                        if not ok:
                            status, err_bit = E_BAD_NORMAL, header_bit
                            break
                    normal_seen = nvalid = 1
                    normal_override = 1
                else:
                    d0 = _signed(_sub(data, h6, length, pos, tl, n), n) << sh
                    d1 = _signed(_sub(data, h6, length, pos, tl + n, n), n) << sh
                    d2 = _signed(_sub(data, h6, length, pos, tl + 2 * n, n), n) << sh
                    d3 = _signed(_sub(data, h6, length, pos, tl + 3 * n, n), n) << sh if cap else 0
                    if ab:
                        cr, cg, cb = _wrap16(d0), _wrap16(d1), _wrap16(d2)
                        if cap:
                            ca = _wrap16(d3)
                    else:
                        cr, cg, cb = _wrap16(cr + d0), _wrap16(cg + d1), _wrap16(cb + d2)
                        if cap:
                            ca = _wrap16(ca + d3)
                    color_seen = 1
                    color_override = 1
                pos += body_len
            elif kind == K_PASS:
                if pos + 56 > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                pos += 56
            elif kind == K_SKIP8:
                if pos + 8 > nbits:
                    status, err_bit = E_TRUNCATED, pos
                    break
                pos += 8
            # K_EOS and K_RESERVED: no body, no effect
            header = next_header
            header_bit = next_bit
        if not emit:
            continue
        # ---- output one vertex (spec 12.12.1)
        if n_ev >= cap_events:
            status, err_bit = E_CAPACITY, ev_at
            break
        flag = VF_TEX if tex else 0
        if color_seen:
            if tex:
                tex_seen = 1
            else:
                color_plain_seen = 1
        if cap:
            cap_seen = 1
        # the vertex's normal code; sextant -1 = no normal decoded yet (Java 3D's zero normal)
        if nvalid:
            osx, ooc, onu, onv = sx, oc, nu, nv
        else:
            osx, ooc, onu, onv = -1, 0, 0, 0
        vid = -1
        if kind == K_MESHREF:
            cand = mb_vertex[slot]
            if cand >= 0:
                same = (vpos[cand, 0] == cx and vpos[cand, 1] == cy and vpos[cand, 2] == cz
                        and vnrm[cand, 0] == osx and vnrm[cand, 1] == ooc and vnrm[cand, 2] == onu
                        and vnrm[cand, 3] == onv and vcol[cand, 0] == cr and vcol[cand, 1] == cg
                        and vcol[cand, 2] == cb and vcol[cand, 3] == ca and vflag[cand] == flag)
                if same:
                    vid = cand
        if vid < 0:
            vid = n_v
            n_v += 1
            vpos[vid, 0], vpos[vid, 1], vpos[vid, 2] = cx, cy, cz
            vnrm[vid, 0], vnrm[vid, 1], vnrm[vid, 2], vnrm[vid, 3] = osx, ooc, onu, onv
            vcol[vid, 0], vcol[vid, 1], vcol[vid, 2], vcol[vid, 3] = cr, cg, cb, ca
            vflag[vid] = flag
        if kind == K_VERTEX and aux:
            mb_vertex[top] = vid
        ev_bit[n_ev] = ev_at
        ev_kind[n_ev] = EV_VERTEX if kind == K_VERTEX else EV_MESHREF
        ev_rep[n_ev] = rep
        ev_aux[n_ev] = aux
        ev_vertex[n_ev] = vid
        n_ev += 1
        normal_override = 0
        color_override = 0
        # ---- assembly (section 10)
        if buffer_type == 0:
            points[n_pt] = vid
            n_pt += 1
        elif buffer_type == 1:
            if line_last < 0 or ((rep == 0 or rep == 1) and line_len >= 2):
                line_len = 0
            if line_len > 0:
                lines[n_line, 0], lines[n_line, 1] = line_last, vid
                n_line += 1
            line_last = vid
            line_len += 1
        else:
            restart = rep == 0 or rep == 1
            if restart and (have == 0 or have >= 3):
                sa, sb, sc = vid, -1, -1
                have = 1
                flip = 1 if rep == 0 else 0
                strip_bit = ev_at
                continue
            if have == 0:
                sa, have, flip, strip_bit = vid, 1, 0, ev_at
                continue
            if have == 1:
                sb, have = vid, 2
                continue
            if have == 2:
                sc, have = vid, 3
            elif rep == 2:
                sb, sc = sc, vid
            else:
                sa, sb, sc = sb, sc, vid
                flip = 1 - flip
            if flip:
                tris[n_tri, 0], tris[n_tri, 1], tris[n_tri, 2] = sc, sb, sa
            else:
                tris[n_tri, 0], tris[n_tri, 1], tris[n_tri, 2] = sa, sb, sc
            tri_mode[n_tri] = rnt | (rct << 1) | (flip << 2)
            n_tri += 1
    if status == OK and buffer_type == 2 and 0 < have < 3:
        status, err_bit = E_SHORT_STRIP, strip_bit
    flags = np.array([normal_seen, color_plain_seen, tex_seen, cap_seen, pos], np.int64)
    return (status, err_bit, flags,
            ev_bit[:n_ev], ev_kind[:n_ev], ev_rep[:n_ev], ev_aux[:n_ev], ev_vertex[:n_ev],
            vpos[:n_v], vnrm[:n_v], vcol[:n_v], vflag[:n_v],
            tris[:n_tri], tri_mode[:n_tri], lines[:n_line], points[:n_pt])
