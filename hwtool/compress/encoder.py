"""The compressed-geometry encoder (spec 12.13; compressed-geometry.md sections 2-11).

`encode_mesh` quantizes (positions, normals, colors or texture coordinates),
builds the generalized triangle mesh (`meshbuilder`), delta-codes every sent
vertex against the previous output vertex (a mesh-buffer reference included,
compressed-geometry.md 6-8), chooses each table's tokens and optimal
length-limited tags (`huffman`) and writes the stream Java 3D reads:
SET_STATE, the SET_TABLEs, the vertices and references with header
forwarding, and the end padding to 64 bits (section 2).

Differences from what Java 3D's compressor writes, all within the format:
the first position and color are relative to the decoder's zero state (so no
absolute token is needed), pushes are chosen per vertex, replacement codes 2
and 3 are mixed in one strip, restarts may be clockwise, and tables come
from the stream's actual statistics.

The bit packing runs in the same numba kernel that lays out the commands:
`bits.pack_fields` (numpy) costs about 1.8 s per million fields, far too slow
for the encoder's throughput target.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field

import numpy as np

from ..model.geometry import BufferType, CompressedGeometry, DataPresent
from . import huffman
from .aot import entry, njit
from .meshbuilder import drop_degenerate, sequence_buffer
from .normals import encode_normal_rows, relative_delta
from .quantize import EncodeError, quantize_colors, quantize_positions, quantize_texcoords, quantum
from .walk_cache import WalkCache

TABLE_POSITION, TABLE_COLOR, TABLE_NORMAL = 0, 1, 2
NORMAL_ABS_EXTRA = 6   # sextant + octant bits of an absolute normal
RETABLE_BLOCK = 16384  # sent vertices per block where a table may be re-chosen


@dataclass
class EncodedMesh:
    """A stream plus the transform that maps it back to model coordinates (spec 12.13.3)."""

    geometry: CompressedGeometry
    center: np.ndarray
    scale: float
    stats: dict = field(default_factory=dict)


_WALKS = WalkCache()
"""Walks of recent triangle sets (`walk_cache`): animation frames skip `build_mesh`."""


def forget_walks() -> None:
    """Empty the walk cache (benchmarks timing `build_mesh` in repeated encodes of one mesh)."""
    global _WALKS
    _WALKS = WalkCache()


def encode_mesh(positions, triangles=None, *, normals=None, colors=None, texcoords=None,
                lines=None, points=None, position_bits: int = 16, normal_bits: int = 6,
                color_bits: int = 8, texcoord_bits: int = 12, walk_positions=None) -> EncodedMesh:
    """Compress one buffer of triangles, lines or points (exactly one of them).

    Attributes are per vertex (split vertices at hard edges before calling).
    The stream holds (p - center) / scale in the normalized cube.  `stats`
    reports sizes, command counts and the quantization actually used.
    `walk_positions` (N, 3), default `positions`, are what the mesh builder
    orders its start triangles by: frames of one animation given the same (the
    rest pose, say) share one generalized mesh, built once (`walk_cache`).
    """
    return encode_frames([positions], triangles, normals=None if normals is None else [normals],
                         colors=colors, texcoords=texcoords, lines=lines, points=points,
                         position_bits=position_bits, normal_bits=normal_bits, color_bits=color_bits,
                         texcoord_bits=texcoord_bits, walk_positions=walk_positions)[0]


def encode_frames(positions, triangles=None, *, normals=None, colors=None, texcoords=None,
                  lines=None, points=None, position_bits: int = 16, normal_bits: int = 6,
                  color_bits: int = 8, texcoord_bits: int = 12, walk_positions=None) -> list[EncodedMesh]:
    """`encode_mesh` of each frame of an animation: frame f has positions ``positions[f]``
    and normals ``normals[f]`` (a sequence of (N, 3) arrays, or None); the primitives,
    colors or texture coordinates and bit counts are the same for all.

    What the frames share is done once, not per frame: the argument checks, the
    generalized mesh (when it does not depend on the frame's positions: lines, points,
    or triangles ordered by `walk_positions`) and the whole color or texture coordinate
    stream (deltas, tables).  A baked animation's hundreds of frames spend their time
    in the per-frame work only: quantization, normals, position and normal tables, the
    bit layout.  The first frame is `encode_mesh`'s byte for byte; each later frame's
    position and normal token searches start from the frame before's tables (a local
    search, `huffman.choose_segment_tables`), so its tables may differ from what a lone
    encode would choose, never what it decodes to (docs/encoder.md: 4x fewer search
    steps, 0.1 % smaller on 24_animation_pointer).  (Frames on threads did not pay.)
    """
    if normals is not None and len(normals) != len(positions):
        raise EncodeError(f"{len(normals)} normal arrays for {len(positions)} frames",
                          code="HW-E-ENCODE-SHAPE")
    _check_arguments(triangles, lines, points, colors, texcoords, normal_bits)
    positional = triangles is not None and walk_positions is None   # each frame walks its own way
    shared = []
    seeds: dict = {}      # the last frame's position and normal tables: where the next one's search starts

    def frame(f: int) -> EncodedMesh:
        t_start = time.perf_counter()
        qpos, center, scale = quantize_positions(positions[f], position_bits)
        nverts = qpos.shape[0]
        normal_codes = None
        if normals is not None and normals[f] is not None:
            normal_codes = _encode_normals(normals[f], nverts, normal_bits)
        if shared and shared[0][0].n_vertices == nverts:
            topology, attributes = shared[0]
            t_built = time.perf_counter()
        else:
            topology = _topology(triangles, lines, points, nverts, _walk_grid(qpos, walk_positions, triangles,
                                                                              position_bits))
            t_built = time.perf_counter()
            attributes = _attribute_stream(colors, texcoords, color_bits, texcoord_bits, nverts, topology)
            if not positional and not shared:
                shared.append((topology, attributes))
        return _finish(topology, qpos, center, scale, position_bits, normal_codes, normal_bits,
                       attributes, t_start, t_built, seeds)

    out: list[EncodedMesh] = []
    for f in range(len(positions)):
        if f and _same_bits(positions[f], positions[f - 1]) and (
                normals is None or _same_bits(normals[f], normals[f - 1])):
            # a frame held from the one before (weights constant for a while): not re-encoded
            held = out[-1]
            out.append(dataclasses.replace(held, geometry=dataclasses.replace(held.geometry),
                                           center=held.center.copy(), stats=dict(held.stats)))
        else:
            out.append(frame(f))
    return out


def _same_bits(a, b) -> bool:
    """Whether two frames' arrays are equal bit for bit (so encode to the same bytes; -0.0
    and 0.0 differ, NaN equals itself)."""
    if a is b:
        return True
    if a is None or b is None:
        return False
    a, b = np.asarray(a), np.asarray(b)
    # bytes compared: 5 us for 3,000 vertices, where array_equal of int64 views took 12 us
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _walk_grid(qpos, walk_positions, triangles, position_bits):
    """What orders the mesh builder: the quantized `walk_positions` if given (triangles only)."""
    if walk_positions is None or triangles is None:
        return qpos
    return quantize_positions(walk_positions, position_bits)[0]


def _check_arguments(triangles, lines, points, colors, texcoords, normal_bits) -> None:
    kinds = [x is not None for x in (triangles, lines, points)]
    if sum(kinds) > 1:
        raise EncodeError("a stream holds one kind of primitive: give triangles, lines or points",
                          code="HW-E-ENCODE-ARGS")
    if colors is not None and texcoords is not None:
        raise EncodeError("the color slot carries either colors or texture coordinates, not both",
                          code="HW-E-ENCODE-ARGS")
    if not isinstance(normal_bits, (int, np.integer)) or not 0 <= normal_bits <= 6:
        raise EncodeError(f"normal bits must be an integer 0..6, got {normal_bits!r}",
                          code="HW-E-ENCODE-BITS")


@dataclass
class _Topology:
    """The command sequence of a stream: what is sent, referenced and pushed, in order."""

    buffer_type: BufferType
    n_vertices: int
    n_prims: int
    dropped: int
    vertex: np.ndarray     # output vertex -> source vertex
    code: np.ndarray       # replacement codes
    is_ref: np.ndarray
    ref_index: np.ndarray
    push: np.ndarray
    sent_at: np.ndarray    # output indices of the vertices sent (not mesh-buffer references)
    starts: list[int]      # sent-vertex indices where a table may be re-chosen

    @property
    def n_sent(self) -> int:
        return len(self.sent_at)

    @functools.cached_property
    def no_absolute(self) -> np.ndarray:
        """-1 per sent vertex: the `need_abs` of tables without absolute tokens."""
        return np.full(self.n_sent, -1, np.int64)

    @functools.cached_property
    def counts(self) -> tuple[int, int]:
        """(pushes, restarts) for the stats, counted once for all frames."""
        restarts = int((self.code[:len(self.vertex)] <= 1).sum()) if self.buffer_type == BufferType.TRIANGLE else 0
        return int(self.push.sum()), restarts


def _topology(triangles, lines, points, nverts: int, walk_q) -> _Topology:
    """Generalized mesh (triangles, ordered by `walk_q`), polylines or points of the stream."""
    dropped = 0
    if lines is not None:
        buffer_type = BufferType.LINE
        seg = _indices(lines, 2, nverts, "lines")
        vertex, code = _line_sequence(seg, nverts)
        is_ref, ref_index, push = sequence_buffer(vertex, nverts)
        n_prims = seg.shape[0]
    elif points is not None:
        buffer_type = BufferType.POINT
        vertex = _indices(points, 1, nverts, "points").reshape(-1)
        code = np.ones(vertex.shape[0], np.int32)
        is_ref, ref_index, push = sequence_buffer(vertex, nverts)
        n_prims = vertex.shape[0]
    else:
        buffer_type = BufferType.TRIANGLE
        tris = np.zeros((0, 3), np.int32) if triangles is None \
            else _indices(triangles, 3, nverts, "triangles")
        if _count_degenerate(tris):
            tris, dropped = drop_degenerate(tris)
        _check_rows(walk_q, nverts, "walk_positions")
        vertex, code, is_ref, ref_index, push = _WALKS.build(tris, nverts, walk_q)
        n_prims = tris.shape[0]
    sent_at = np.flatnonzero(~is_ref)
    return _Topology(buffer_type, nverts, n_prims, dropped, np.ascontiguousarray(vertex, dtype=np.int32),
                     code, is_ref, ref_index, push, sent_at, _block_starts(len(sent_at)))


@dataclass
class _AttributeStream:
    """The color slot of a stream: colors (with or without alpha) or texture coordinates."""

    present: DataPresent
    cap: bool
    tex: bool
    tables: list
    tokens: np.ndarray
    components: np.ndarray
    ncomp: int
    bits: int | None


def _attribute_stream(colors, texcoords, color_bits, texcoord_bits, nverts,
                      top: _Topology) -> _AttributeStream:
    """Quantized colors or texture coordinates, their deltas along the stream and tables."""
    if colors is None and texcoords is None:
        return _AttributeStream(DataPresent.NONE, False, False, [], np.zeros(0, np.int64),
                                np.zeros((1, 4), np.int64), 0, None)   # components: read only with colors
    if texcoords is not None:
        present = DataPresent.TEXCOORDS
        qt = quantize_texcoords(texcoords, texcoord_bits)
        _check_rows(qt, nverts, "texcoords")
        qcol = np.concatenate([qt, np.zeros((nverts, 1), np.int32)], axis=1)
        cshift = 15 - texcoord_bits
        bits = int(texcoord_bits)
    else:
        present = DataPresent.COLORS
        qcol = quantize_colors(colors, color_bits)
        _check_rows(qcol, nverts, "colors")
        if qcol.shape[1] == 4:
            present |= DataPresent.ALPHA
        cshift = 15 - min(int(color_bits), 15)
        bits = min(int(color_bits), 15)
    ncomp = qcol.shape[1]
    ccomp, c_need = _sent_deltas(np.ascontiguousarray(qcol), top.vertex, top.sent_at, cshift)
    tables, tokens = huffman.choose_segment_tables(c_need, top.no_absolute, top.starts, k=ncomp,
                                                   shift=cshift, max_n=16 - cshift)
    return _AttributeStream(present, ncomp == 4 and texcoords is None, texcoords is not None, tables, tokens,
                            ccomp, ncomp, bits)


def _finish(top: _Topology, qpos, center, scale, position_bits, normal_codes, normal_bits,
            attrs: _AttributeStream, t_start: float, t_built: float, seeds: dict) -> EncodedMesh:
    """Position and normal deltas and tables, the stream's layout and its stats.  `seeds`
    holds the frame before's position and normal tables (the token searches start from
    them, `huffman.choose_segment_tables`) and gets this frame's."""
    sent_at = top.sent_at
    n_sent = top.n_sent
    # positions: relative to the previous output vertex, 16-bit wrap (section 6); the kernels'
    # int64 arguments go as Python ints (aot types an int in 0.3 us, a numpy scalar in 7 us)
    pshift = 16 - position_bits
    pcomp, p_need = _sent_deltas(qpos, top.vertex, sent_at, pshift)
    pos_tables, pos_tok = huffman.choose_segment_tables(p_need, top.no_absolute, top.starts, k=3,
                                                        shift=pshift, max_n=position_bits,
                                                        seed=seeds.get("position"))
    seeds["position"] = pos_tables[0][1] if len(pos_tables) == 1 else None
    present = attrs.present
    bnv = normal_codes is not None
    n_tables = []
    n_tok = np.zeros(0, np.int64)
    n_fields = np.zeros((1, 6), np.int64)      # read by the writer only with normals
    if bnv:
        present |= DataPresent.NORMALS
        n_tables, n_tok, n_fields = _normal_deltas(normal_codes, normal_bits, top.vertex, sent_at, top.starts,
                                                   seeds.get("normal"))
        seeds["normal"] = n_tables[0][1] if len(n_tables) == 1 else None
    bcv = attrs.ncomp > 0
    t_tables = time.perf_counter()

    prefix, mid_at, mid_off, mid_pieces = _table_pieces(bnv, bcv, attrs.cap, attrs.tex, pos_tables,
                                                        attrs.tables, n_tables, sent_at)
    data = _write_stream(prefix, mid_at, mid_off, mid_pieces, top.is_ref, top.code, top.ref_index, top.push,
                         bnv, bcv, pos_tables, pos_tok, pcomp, n_tables, n_tok, n_fields,
                         attrs.tables, attrs.tokens, attrs.components, attrs.ncomp)
    t_end = time.perf_counter()

    geometry = CompressedGeometry(buffer_type=top.buffer_type, data_present=present, data=data)
    n_prims = top.n_prims
    n_refs = len(top.vertex) - n_sent
    triangles = top.buffer_type == BufferType.TRIANGLE
    stats = {
        "buffer_type": top.buffer_type.name.lower(),
        "primitives": int(n_prims),
        "triangles": int(n_prims) if triangles else 0,
        "vertices": int(qpos.shape[0]),
        "bytes": len(data),
        "bits_per_primitive": 8.0 * len(data) / n_prims if n_prims else 0.0,
        "vertex_commands": n_sent,
        "mesh_references": n_refs,
        "pushes": top.counts[0],
        "restarts": top.counts[1],
        "vertex_commands_per_primitive": n_sent / n_prims if n_prims else 0.0,
        "mesh_references_per_primitive": n_refs / n_prims if n_prims else 0.0,
        "dropped_degenerate": int(top.dropped),
        "position_bits": int(position_bits),
        "normal_bits": int(normal_bits) if bnv else None,
        "color_bits": attrs.bits,
        "position_quantum": quantum(position_bits, scale),
        "tables": {name: [(int(t.absolute), t.n, t.shift, length)
                          for t, length in zip(tabs[0][1].tokens, tabs[0][1].tag_lengths)] if tabs else []
                   for name, tabs in (("position", pos_tables), ("color", attrs.tables),
                                      ("normal", n_tables))},
        "table_segments": {"position": len(pos_tables), "color": len(attrs.tables), "normal": len(n_tables)},
        "timings_ms": {"mesh": 1e3 * (t_built - t_start), "tables": 1e3 * (t_tables - t_built),
                       "write": 1e3 * (t_end - t_tables)},
    }
    return EncodedMesh(geometry=geometry, center=np.asarray(center, dtype=np.float64),
                       scale=float(scale), stats=stats)


def _indices(array, width, nverts, what) -> np.ndarray:
    a = np.asarray(array)
    if a.size == 0:
        return np.zeros((0, width), np.int32)
    if not np.issubdtype(a.dtype, np.integer):
        if not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
            raise EncodeError(f"{what} must be integer vertex indices", code="HW-E-ENCODE-VALUE")
    a = a.reshape(-1, width)
    if a.min() < 0 or a.max() >= nverts:
        raise EncodeError(f"{what} index out of range 0..{nverts - 1}", code="HW-E-ENCODE-INDEX")
    return np.ascontiguousarray(a, dtype=np.int32)


def _check_rows(values, nverts, what):
    if values.shape[0] != nverts:
        raise EncodeError(f"{what} has {values.shape[0]} rows for {nverts} vertices",
                          code="HW-E-ENCODE-SHAPE")


def _encode_normals(normals, nverts, normal_bits):
    """Checked normals -> (N, 4) rows (sextant, octant, u, v) at `normal_bits` (spec 12.13.4)."""
    nrm = np.asarray(normals, dtype=np.float64)
    if nrm.ndim != 2 or nrm.shape[1] != 3:
        raise EncodeError(f"normals must be (N, 3), got {nrm.shape}", code="HW-E-ENCODE-SHAPE")
    _check_rows(nrm, nverts, "normals")
    if nrm.size and not np.isfinite(nrm).all():
        raise EncodeError("normals contain NaN or infinity", code="HW-E-ENCODE-VALUE")
    return encode_normal_rows(nrm, int(normal_bits))


def _block_starts(count: int) -> list[int]:
    """Where a table may change: every RETABLE_BLOCK sent vertices (at most 16 blocks)."""
    block = max(RETABLE_BLOCK, -(-count // 16))
    return list(range(0, count, block))


def _normal_deltas(codes, normal_bits, vertex, sent_at, starts, seed=None):
    """Tables, token per sent vertex and fields (sextant, octant, u, v, du, dv) >> shift;
    the writer takes (u, v) or (du, dv) by the token (section 8).  `seed`: where the
    token search starts (`huffman.choose_segment_tables`)."""
    nshift = 6 - normal_bits
    fields, need_rel, need_abs = _normal_fields(codes, vertex, sent_at, nshift)
    tables, tok = huffman.choose_segment_tables(need_rel, need_abs, starts, k=2, shift=nshift, max_n=7,
                                                extra_abs_bits=NORMAL_ABS_EXTRA, seed=seed)
    return tables, tok, fields


@entry
@njit(cache=True, nogil=True)
def _sent_deltas(values, vertex, sent_at, shift):
    """Per sent vertex: its values (N, k) s.15 minus the previous output vertex's (zero
    before the first), 16-bit wrap, >> shift; and the signed bits that needs (>= 1)."""
    k = values.shape[1]
    comp = np.empty((sent_at.shape[0], k), np.int64)
    need = np.empty(sent_at.shape[0], np.int64)
    for j in range(sent_at.shape[0]):
        i = sent_at[j]
        v = vertex[i]
        p = vertex[i - 1] if i > 0 else -1
        magnitude = 0          # OR of x (or ~x when negative): its bits decide the count
        nonzero = False
        for c in range(k):
            base = values[p, c] if p >= 0 else 0
            x = (((values[v, c] - base + 32768) & 0xFFFF) - 32768) >> shift
            comp[j, c] = x
            magnitude |= ~x if x < 0 else x
            nonzero |= x != 0
        need[j] = huffman.unsigned_bit_count(magnitude) + 1 if nonzero else 1
    return comp, need


@entry
@njit(cache=True, nogil=True)
def _normal_fields(codes, vertex, sent_at, shift):
    """Per sent vertex: (sextant, octant, u, v, du, dv) >> shift relative to the previous
    output vertex (the zero state before the first), the bits a relative token needs
    (-1 when no wrap rule reaches it) and an absolute one needs."""
    fields = np.empty((sent_at.shape[0], 6), np.int64)
    need_rel = np.empty(sent_at.shape[0], np.int64)
    need_abs = np.empty(sent_at.shape[0], np.int64)
    for j in range(sent_at.shape[0]):
        i = sent_at[j]
        x = vertex[i]
        p = vertex[i - 1] if i > 0 else -1
        s, o, u, v = codes[x, 0], codes[x, 1], codes[x, 2], codes[x, 3]
        if p >= 0:
            ok, du, dv = relative_delta(codes[p, 0], codes[p, 1], codes[p, 2], codes[p, 3], s, o, u, v)
        else:
            ok, du, dv = relative_delta(0, 0, 0, 0, s, o, u, v)
        fields[j, 0] = s
        fields[j, 1] = o
        fields[j, 2] = u >> shift
        fields[j, 3] = v >> shift
        fields[j, 4] = du >> shift
        fields[j, 5] = dv >> shift
        need_rel[j] = huffman.signed_bit_count2(du >> shift, dv >> shift) if ok else -1
        need_abs[j] = huffman.unsigned_bit_count((u >> shift) | (v >> shift))
    return fields, need_rel, need_abs


@entry
@njit(cache=True, nogil=True)
def _count_degenerate(tris):
    count = 0
    for t in range(tris.shape[0]):
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        if a == b or b == c or a == c:
            count += 1
    return count


def _line_sequence(seg: np.ndarray, nverts: int):
    """Polylines covering every segment once, in its own direction (section 10, line buffers)."""
    return _chain_lines(seg, np.int32(nverts))


@entry
@njit(cache=True, nogil=True)
def _chain_lines(seg, n):
    count = np.zeros(n + 1, np.int64)
    for e in range(seg.shape[0]):
        count[seg[e, 0] + 1] += 1
    for v in range(n):
        count[v + 1] += count[v]
    fill = count[:-1].copy()
    out_edges = np.empty(seg.shape[0], np.int64)
    for e in range(seg.shape[0]):
        a = seg[e, 0]
        out_edges[fill[a]] = e
        fill[a] += 1
    used = np.zeros(seg.shape[0], np.bool_)
    cursor = count[:-1].copy()
    vertex = np.empty(2 * seg.shape[0], np.int32)
    code = np.empty(2 * seg.shape[0], np.int32)
    k = 0
    for e0 in range(seg.shape[0]):
        if used[e0]:
            continue
        used[e0] = True
        vertex[k] = seg[e0, 0]
        code[k] = 1
        k += 1
        cur = seg[e0, 1]
        vertex[k] = cur
        code[k] = 3
        k += 1
        while True:
            nxt = -1
            while cursor[cur] < count[cur + 1]:
                e = out_edges[cursor[cur]]
                cursor[cur] += 1
                if not used[e]:
                    nxt = e
                    break
            if nxt < 0:
                break
            used[nxt] = True
            cur = seg[nxt, 1]
            vertex[k] = cur
            code[k] = 3
            k += 1
    return vertex[:k].copy(), code[:k].copy()


# ---------------------------------------------------------------------------------------------
# stream layout


def _set_table_piece(table_no: int, token: huffman.Token, tag: int, tag_length: int):
    """SET_TABLE: header 00010 TT A6, body A5..A0 L(4) X S(4) (section 4)."""
    address = (1 << tag_length) | tag
    length = token.data_length
    if table_no != TABLE_NORMAL and length == 16:
        length = 0
    header = (0b00010 << 3) | (table_no << 1) | (address >> 6)
    body = ((address & 0x3F) << 9) | (length << 5) | (int(token.absolute) << 4) | token.shift
    return header, 8, body, 15


def _table_pieces(bnv, bcv, cap, tex, pos_tables, c_tables, n_tables, sent_at):
    """SET_STATE (header 00011 rnt rct bnv, body bcv cap tex) and the first SET_TABLEs as
    the prefix; later segments' SET_TABLEs as (output index, pieces) before that vertex."""
    prefix = [((0b00011 << 3) | int(bnv), 8, (int(bcv) << 2) | (int(cap) << 1) | int(tex), 3)]
    later: dict[int, list] = {}
    for table_no, segments in ((TABLE_POSITION, pos_tables), (TABLE_COLOR, c_tables),
                               (TABLE_NORMAL, n_tables)):
        for start, table in segments:
            pieces = [_set_table_piece(table_no, token, tag, length)
                      for token, tag, length in zip(table.tokens, table.tags, table.tag_lengths)]
            (prefix if start == 0 else later.setdefault(int(sent_at[start]), [])).extend(pieces)
    mid_at = np.array(sorted(later), dtype=np.int64)
    mid_off = np.zeros(len(mid_at) + 1, dtype=np.int64)
    rows = []
    for i, at in enumerate(mid_at.tolist()):
        rows.extend(later[at])
        mid_off[i + 1] = len(rows)
    return (np.array(prefix, dtype=np.int64).reshape(-1, 4), mid_at, mid_off,
            np.array(rows, dtype=np.int64).reshape(-1, 4))


def _table_arrays(segments):
    """(tags, tag lengths, n, absolute flags) of the segments' tokens in order, for `_emit`."""
    rows = [(tag, length, t.n, t.absolute) for _, table in segments
            for t, tag, length in zip(table.tokens, table.tags, table.tag_lengths)]
    if not rows:
        return np.zeros(1, np.int64), np.zeros(1, np.int64), np.zeros(1, np.int64), np.zeros(1, np.bool_)
    columns = np.array(rows, np.int64).T.copy()
    return columns[0], columns[1], columns[2], columns[3].astype(np.bool_)


def _write_stream(prefix, mid_at, mid_off, mid_pieces, is_ref, code, ref_index, push, bnv, bcv,
                  pos_tables, pos_tok, pcomp, n_tables, n_tok, n_fields, c_tables, c_tok, c_comp,
                  ncomp) -> bytes:
    p_tag, p_len, p_n, _ = _table_arrays(pos_tables)
    n_tag, n_len, n_n, n_abs = _table_arrays(n_tables)
    c_tag, c_len, c_n, _ = _table_arrays(c_tables)
    L = is_ref.shape[0]
    bound = 64 * (prefix.shape[0] + mid_pieces.shape[0] + 4) + L * (8 + 51 + 6 + 40 + 6 + 70 + 8) + 256
    buf = np.zeros(bound // 8 + 16, np.uint8)
    nbits = _emit(buf, prefix, mid_at, mid_off, mid_pieces, is_ref, code, ref_index,
                  push, bool(bnv), bool(bcv),
                  np.asarray(pos_tok, np.int64), np.ascontiguousarray(pcomp, np.int64), p_tag, p_len, p_n,
                  np.asarray(n_tok, np.int64), np.ascontiguousarray(n_fields, np.int64),
                  n_tag, n_len, n_n, n_abs,
                  np.asarray(c_tok, np.int64), np.ascontiguousarray(c_comp, np.int64),
                  c_tag, c_len, c_n, int(ncomp))
    return buf[:nbits // 8].tobytes()


@njit(cache=True, nogil=True)
def _put(buf, pos, value, nbits):
    """MSB-first: the low `nbits` (<= 32) bits of value at bit `pos` of the zeroed buffer
    (5 spare bytes at its end): one shift and five byte ORs."""
    b = pos >> 3
    x = (value & ((1 << nbits) - 1)) << (40 - (pos & 7) - nbits)
    buf[b] |= np.uint8((x >> 32) & 0xFF)
    buf[b + 1] |= np.uint8((x >> 24) & 0xFF)
    buf[b + 2] |= np.uint8((x >> 16) & 0xFF)
    buf[b + 3] |= np.uint8((x >> 8) & 0xFF)
    buf[b + 4] |= np.uint8(x & 0xFF)
    return pos + nbits


@njit(cache=True, nogil=True)
def _flush(buf, pos, bv, bl, row, count):
    """Write the pending body: fields bv[row, :count] of lengths bl[row, :count]."""
    for k in range(count):
        pos = _put(buf, pos, bv[row, k], bl[row, k])
    return pos


@njit(cache=True, nogil=True)
def _subcommand(sv, sl, sc, bv, bl, row, count):
    """Split subcommand fields S into its 6 header bits and the body fields appended to
    bv[row]/bl[row] after `count` fields.

    Returns (header6, new count).  Encoders keep |S| >= 6 (section 4).
    """
    need = 6
    header = 0
    k = 0
    while need > 0 and k < sc:
        length = sl[k]
        if length <= need:
            header = (header << length) | (sv[k] & ((1 << length) - 1))
            need -= length
            k += 1
        else:
            rest = length - need
            header = (header << need) | ((sv[k] >> rest) & ((1 << need) - 1))
            bv[row, count] = sv[k] & ((1 << rest) - 1)
            bl[row, count] = rest
            count += 1
            need = 0
            k += 1
    header <<= need
    while k < sc:
        bv[row, count] = sv[k]
        bl[row, count] = sl[k]
        count += 1
        k += 1
    return header, count


@entry
@njit(cache=True, nogil=True)
def _emit(buf, prefix, mid_at, mid_off, mid_pieces, is_ref, code, ref_index, push, bnv, bcv,
          p_tok, pcomp, p_tag, p_len, p_n,
          n_tok, n_fields, n_tag, n_len, n_n, n_abs,
          c_tok, c_comp, c_tag, c_len, c_n, ncomp):
    """Lay out every command with header forwarding (section 2): each command's header
    goes out before the previous command's body, so two body buffers alternate (rows of
    bv/bl: `cur` pending, 1 - cur being filled; rows, not two arrays swapped, since
    numba reference-counts every array assignment).  Returns the bit count."""
    pos = 0
    bv = np.zeros((2, 16), np.int64)
    bl = np.zeros((2, 16), np.int64)
    cur = 0
    bv[0, 0] = 0
    bl[0, 0] = 5               # body of the implicit first V_NO_OP: count 0
    pc = 1
    sv = np.zeros(8, np.int64)
    sl = np.zeros(8, np.int64)
    for r in range(prefix.shape[0]):
        pos = _put(buf, pos, prefix[r, 0], prefix[r, 1])
        pos = _flush(buf, pos, bv, bl, cur, pc)
        bv[cur, 0] = prefix[r, 2]
        bl[cur, 0] = prefix[r, 3]
        pc = 1
    j = 0
    nxt = 0
    for i in range(is_ref.shape[0]):
        while nxt < mid_at.shape[0] and mid_at[nxt] == i:     # a table re-chosen here
            for r in range(mid_off[nxt], mid_off[nxt + 1]):
                pos = _put(buf, pos, mid_pieces[r, 0], mid_pieces[r, 1])
                pos = _flush(buf, pos, bv, bl, cur, pc)
                bv[cur, 0] = mid_pieces[r, 2]
                bl[cur, 0] = mid_pieces[r, 3]
                pc = 1
            nxt += 1
        if is_ref[i]:
            pos = _put(buf, pos, (1 << 5) | (ref_index[i] << 1) | (code[i] >> 1), 8)
            pos = _flush(buf, pos, bv, bl, cur, pc)
            bv[cur, 0] = code[i] & 1
            bl[cur, 0] = 1
            pc = 1
            continue
        # VERTEX: header 01 S[0..5], body rep mbp S[6..]
        t = p_tok[j]
        n = p_n[t]
        sv[0] = p_tag[t]
        sl[0] = p_len[t]
        for c in range(3):
            sv[1 + c] = pcomp[j, c] & ((1 << n) - 1)
            sl[1 + c] = n
        new = 1 - cur
        bv[new, 0] = code[i]
        bl[new, 0] = 2
        bv[new, 1] = 1 if push[i] else 0
        bl[new, 1] = 1
        h, npc = _subcommand(sv, sl, 4, bv, bl, new, 2)
        pos = _put(buf, pos, (1 << 6) | h, 8)
        pos = _flush(buf, pos, bv, bl, cur, pc)
        cur, pc = new, npc
        if bnv:
            t = n_tok[j]
            n = n_n[t]
            sc = 0
            sv[sc] = n_tag[t]
            sl[sc] = n_len[t]
            sc += 1
            if n_abs[t]:
                sv[sc] = n_fields[j, 0]
                sl[sc] = 3
                sv[sc + 1] = n_fields[j, 1]
                sl[sc + 1] = 3
                sc += 2
            uv = 2 if n_abs[t] else 4      # (u, v) or (du, dv)
            for c in range(2):
                sv[sc] = n_fields[j, uv + c] & ((1 << n) - 1)
                sl[sc] = n
                sc += 1
            new = 1 - cur
            h, npc = _subcommand(sv, sl, sc, bv, bl, new, 0)
            pos = _put(buf, pos, h, 6)
            pos = _flush(buf, pos, bv, bl, cur, pc)
            cur, pc = new, npc
        if bcv:
            t = c_tok[j]
            n = c_n[t]
            sv[0] = c_tag[t]
            sl[0] = c_len[t]
            for c in range(ncomp):
                sv[1 + c] = c_comp[j, c] & ((1 << n) - 1)
                sl[1 + c] = n
            new = 1 - cur
            h, npc = _subcommand(sv, sl, 1 + ncomp, bv, bl, new, 0)
            pos = _put(buf, pos, h, 6)
            pos = _flush(buf, pos, bv, bl, cur, pc)
            cur, pc = new, npc
        j += 1
    # end: V_NO_OP header + last body, then no-op padding to 64 bits (section 2)
    pos = _put(buf, pos, 1, 8)
    pos = _flush(buf, pos, bv, bl, cur, pc)
    if pos % 64 != 0:
        pos = _put(buf, pos, 1, 8)
        p = (64 - pos % 64) % 64
        if p < 5:
            p += 64
        if p <= 36:
            pos = _put(buf, pos, p - 5, 5)
            pos += p - 5
        else:
            pos = _put(buf, pos, 19, 5)
            pos += 19
            pos = _put(buf, pos, 1, 8)
            rest = p - 32
            pos = _put(buf, pos, rest - 5, 5)
            pos += rest - 5
    return pos
