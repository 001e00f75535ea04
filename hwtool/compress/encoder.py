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

The bit layout is `layout.py`.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field

import numpy as np

from ..model.geometry import BufferType, CompressedGeometry, DataPresent
from . import huffman, layout, threads
from .aot import entry, njit
from .fields import frame_fields, sent_deltas
from .meshbuilder import drop_degenerate
from .meshbuilder_buffer import sequence_buffer
from .normals import search_windows
from .quantize import (EncodeError, check_bits, quantize_colors, quantize_positions, quantize_texcoords,
                       quantum)
from .walk_cache import WalkCache

NORMAL_ABS_EXTRA = 6   # sextant + octant bits of an absolute normal
RETABLE_BLOCK = 512  # sent vertices per block where a lone stream's table may be re-chosen
MAX_BLOCKS = 64      # a longer stream's blocks are longer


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
                color_bits: int = 8, texcoord_bits: int = 12, walk_positions=None,
                center_scale: tuple | None = None) -> EncodedMesh:
    """Compress one buffer of triangles, lines or points (exactly one of them).

    Attributes are per vertex (split vertices at hard edges before calling).
    The stream holds (p - center) / scale in the normalized cube.  `stats`
    reports sizes, command counts and the quantization actually used.
    `walk_positions` (N, 3), default `positions`, are what the mesh builder
    orders its start triangles by: frames of one animation given the same (the
    rest pose, say) share one generalized mesh, built once (`walk_cache`).  `center_scale`,
    default the bounding box's, is the stream's normalization (`quantize_positions`).
    """
    return encode_frames([positions], triangles, normals=None if normals is None else [normals],
                         colors=colors, texcoords=texcoords, lines=lines, points=points,
                         position_bits=position_bits, normal_bits=normal_bits, color_bits=color_bits,
                         texcoord_bits=texcoord_bits, walk_positions=walk_positions,
                         center_scale=center_scale)[0]


def encode_frames(positions, triangles=None, *, normals=None, colors=None, texcoords=None,
                  lines=None, points=None, position_bits: int = 16, normal_bits: int = 6,
                  color_bits: int = 8, texcoord_bits: int = 12, walk_positions=None,
                  center_scale: tuple | None = None) -> list[EncodedMesh]:
    """`encode_mesh` of each frame of an animation: frame f has positions ``positions[f]``
    and normals ``normals[f]`` (a sequence of (N, 3) arrays, or None); the primitives,
    colors or texture coordinates and bit counts are the same for all.

    What the frames share is done once, not per frame: the argument checks, the
    generalized mesh (when it does not depend on the frame's positions: lines, points,
    or triangles ordered by `walk_positions`) and the whole color or texture coordinate
    stream (deltas, tables).  A baked animation's hundreds of frames spend their time
    in the per-frame work only: quantization, normals, position and normal tables, the
    bit layout, for a batch of frames per kernel call and on two threads
    (`_encode_half`; docs/encoder.md "Batches").  Each frame's stream keeps one table per
    kind (a lone `encode_mesh` may re-table mid-stream, `_block_starts`), so the first frame is
    `encode_mesh`'s byte for byte when that one does not; each later frame's position and normal token searches
    start from the frame before's tables (a local search, `huffman.choose_segment_tables`),
    so its tables may differ from what a lone encode would choose, never what it decodes
    to (docs/encoder.md: 4x fewer search steps, 0.1 % smaller on 24_animation_pointer).
    `center_scale`, when given, normalizes every frame (`encode_mesh`).
    """
    if normals is not None and len(normals) != len(positions):
        raise EncodeError(f"{len(normals)} normal arrays for {len(positions)} frames",
                          code="HW-E-ENCODE-SHAPE")
    _check_arguments(triangles, lines, points, colors, texcoords, normal_bits)
    if len(positions):
        position_bits = check_bits(position_bits, 1, 16, "position bits")
    positional = triangles is not None and walk_positions is None   # each frame walks its own way
    runs: list[_Run] = []
    shared: _Run | None = None
    held = np.zeros(len(positions), np.bool_)
    for f in range(len(positions)):
        if f and _same_bits(positions[f], positions[f - 1]) and (
                normals is None or _same_bits(normals[f], normals[f - 1])):
            held[f] = True  # a frame held from the one before (weights constant for a while): not re-encoded
            continue
        p = _frame_positions(positions[f])
        n = None if normals is None or normals[f] is None else _frame_normals(normals[f], p.shape[0])
        quantized = None if center_scale is None else quantize_positions(p, position_bits, center_scale)
        run = runs[-1] if runs else None
        if shared is not None and shared.top.n_vertices == p.shape[0]:
            top, attrs, build_ms = shared.top, shared.attrs, 0.0
        else:
            t_start = time.perf_counter()
            walk_q = None
            if triangles is not None:
                walk_q = quantized if walk_positions is None and quantized is not None else \
                    quantize_positions(p if walk_positions is None else walk_positions, position_bits)
                if walk_positions is None:
                    quantized = walk_q        # the frame's own grid orders its walk: not made twice
                walk_q = walk_q[0]
            top = _topology(triangles, lines, points, p.shape[0], walk_q, lone=len(positions) == 1)
            attrs = _attribute_stream(colors, texcoords, color_bits, texcoord_bits, p.shape[0], top)
            build_ms = 1e3 * (time.perf_counter() - t_start)
        if run is None or run.top is not top or run.with_normals != (n is not None):
            run = _Run(top, attrs, n is not None)
            runs.append(run)
            if not positional and shared is None:
                shared = run
        run.frames.append((f, p, n, build_ms, quantized))
    out: list = [None] * len(positions)
    seeds: dict = {}      # the last frame's position and normal tables: where the next one's search starts
    window, winner = search_windows(int(normal_bits))
    for run in runs:
        halves = [run.frames[start:end] for start, end in threads.halves(len(run.frames))]
        half_seeds = [dict(seeds) for _ in halves]     # each half starts from what came before the run
        if run.batched:
            done = threads.both(lambda i: _encode_half(run, halves[i], position_bits, normal_bits, window, winner,
                                               half_seeds[i], i), list(range(len(halves))))
        else:
            done = [_encode_one_at_a_time(run, half, position_bits, normal_bits, window, winner, half_seed)
                    for half, half_seed in zip(halves, half_seeds)]
        for half, meshes in zip(halves, done):
            for frame, mesh in zip(half, meshes):
                out[frame[0]] = mesh
        seeds.update(half_seeds[-1])
    for f in np.flatnonzero(held).tolist():
        before = out[f - 1]
        out[f] = dataclasses.replace(before, geometry=dataclasses.replace(before.geometry),
                                     center=before.center.copy(), stats=dict(before.stats))
    return out


FRAME_CHUNK = 16
"""Frames per `fields.frame_fields` call outside the batch kernels (streams of several blocks)."""
FRAME_BATCH = 32
"""Frames per kernel call of a half (`_encode_half`): their fields take ~10 MB for 3,000 vertices."""


@dataclass
class _Run:
    """Consecutive frames sharing one generalized mesh and color stream, all with normals or
    all without: (frame index, positions, normals or None, ms spent on the mesh, the
    frame's `quantize_positions` when its walk needed it, else None) each."""

    top: "_Topology"
    attrs: "_AttributeStream"
    with_normals: bool
    frames: list = field(default_factory=list)
    scratch: dict = field(default_factory=dict)     # per batch half: `buffers`, stacked inputs, layout

    @functools.cached_property
    def stats(self) -> dict:
        """The stats all the run's frames share."""
        top = self.top
        n_prims = top.n_prims
        n_refs = len(top.vertex) - top.n_sent
        return {
            "buffer_type": top.buffer_type.name.lower(),
            "primitives": int(n_prims),
            "triangles": int(n_prims) if top.buffer_type == BufferType.TRIANGLE else 0,
            "vertices": int(top.n_vertices),
            "vertex_commands": top.n_sent,
            "mesh_references": n_refs,
            "pushes": top.counts[0],
            "restarts": top.counts[1],
            "vertex_commands_per_primitive": top.n_sent / n_prims if n_prims else 0.0,
            "mesh_references_per_primitive": n_refs / n_prims if n_prims else 0.0,
            "dropped_degenerate": int(top.dropped),
        }

    def buffers(self, part: int, frames: int) -> list:
        """`fields.frame_fields`'s output arrays for `frames` frames of batch half `part` (0 or 1),
        kept for the next batch: (F, S, 3), (F, S), (F, S', 6), (F, S'), (F, S') int64 with S
        sent vertices, S' = S with normals, else 0."""
        held = self.scratch.get(part)
        if held is None or held[0].shape[0] < frames:
            sent = self.top.n_sent
            normal = sent if self.with_normals else 0
            held = self.scratch[part] = (np.empty((frames, sent, 3), np.int64), np.empty((frames, sent), np.int64),
                                         np.empty((frames, normal, 6), np.int64),
                                         np.empty((frames, normal), np.int64), np.empty((frames, normal), np.int64))
        return [a[:frames] for a in held]

    @functools.cached_property
    def color_rows(self) -> list:
        return _table_rows(self.attrs.tables)

    @functools.cached_property
    def layout_head(self) -> tuple:
        """For `layout._emit_frames`: the SET_STATE and color SET_TABLE rows, the color
        table's arrays (tags, tag lengths, n) and the bytes a frame's stream may take."""
        attrs = self.attrs
        head = layout.table_pieces(self.with_normals, attrs.ncomp > 0, attrs.cap, attrs.tex, [], attrs.tables, [],
                                   self.top.sent_at)[0]
        c_tag, c_len, c_n, _ = layout.table_arrays(attrs.tables)
        bound = layout.stream_bound(head.shape[0] + 2 * huffman.MAX_TOKENS, len(self.top.is_ref))
        return head, c_tag, c_len, c_n, bound

    @property
    def batched(self) -> bool:
        """Whether the frames' tables and layout go through the batch kernels (`_encode_half`):
        streams of one block (one table each, no SET_TABLE mid-stream), vertices sent."""
        return len(self.top.starts) == 1 and len(self.attrs.tables) <= 1 and self.top.n_sent > 0


def _frame_positions(positions) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise EncodeError(f"positions must be (N, 3), got {p.shape}", code="HW-E-ENCODE-SHAPE")
    return p


def _frame_normals(normals, nverts: int) -> np.ndarray:
    nrm = np.asarray(normals, dtype=np.float64)
    if nrm.ndim != 2 or nrm.shape[1] != 3:
        raise EncodeError(f"normals must be (N, 3), got {nrm.shape}", code="HW-E-ENCODE-SHAPE")
    _check_rows(nrm, nverts, "normals")
    return nrm


_NO_NORMALS = np.zeros((0, 0, 3))
_NO_GRIDS = (np.zeros((0, 0, 3), np.int32), np.zeros((0, 3)), np.zeros(0))


def _encode_one_at_a_time(run: _Run, frames: list, position_bits: int, normal_bits: int, window, winner,
                          seeds: dict) -> list[EncodedMesh]:
    """The frames of a half of a run that is not `batched` (streams of several blocks): their
    fields FRAME_CHUNK at a time, then each frame's tables and layout (`_finish`), seeded by the
    frame before's through `seeds`, as `_encode_half` seeds them."""
    out = []
    for c in range(0, len(frames), FRAME_CHUNK):
        chunk = frames[c:c + FRAME_CHUNK]
        t_start = time.perf_counter()
        fields = _chunk_fields(run, chunk, position_bits, normal_bits, window, winner)
        fields_ms = 1e3 * (time.perf_counter() - t_start) / len(chunk)
        for k, (f, p, n, build_ms, _) in enumerate(chunk):
            out.append(_finish(run, k, fields, position_bits, normal_bits, build_ms + fields_ms, seeds))
    return out


def _encode_half(run: _Run, frames: list, position_bits: int, normal_bits: int, window, winner,
                 seeds: dict, part: int) -> list[EncodedMesh]:
    """The frames of a half of a `batched` run, FRAME_BATCH at a time, each batch in three kernel
    calls: their fields (`fields.frame_fields`), tables (`huffman._search_frames`, each frame's
    search seeded by the frame before's, through `seeds`) and layout (`layout._emit_frames`).
    The two halves run at the same time on two threads (`encode_frames`; the kernels release the
    GIL, so one half's Python runs while the other's kernels do), in buffers of their own
    (`part`).  Each half starts from the seeds before the run, and a half's results depend on
    its frames only, so the bytes are the same on any number of cores."""
    out = []
    for b in range(0, len(frames), FRAME_BATCH):
        batch = frames[b:b + FRAME_BATCH]
        t_start = time.perf_counter()
        fields = _chunk_fields(run, batch, position_bits, normal_bits, window, winner, part)
        t_fields = time.perf_counter()
        pos, nrm = _search_part(run, fields, position_bits, normal_bits, seeds)
        t_tables = time.perf_counter()
        buf, nbytes, bound = _emit_part(run, fields, (pos, nrm), position_bits, normal_bits, part)
        t_end = time.perf_counter()
        share = 1e3 / len(batch)
        pos_rows = _rows(pos, 16 - position_bits)
        n_rows = _rows(nrm, 6 - normal_bits) if nrm is not None else [[] for _ in batch]
        for i, frame in enumerate(batch):
            timings = {"mesh": frame[3] + share * (t_fields - t_start), "tables": share * (t_tables - t_fields),
                       "write": share * (t_end - t_tables)}
            out.append(_frame_result(run, buf[i * bound:i * bound + nbytes[i]].tobytes(), fields[0][i],
                                     fields[1][i], position_bits, normal_bits, pos_rows[i], n_rows[i],
                                     (1, int(nrm is not None)), timings))
    return out


def _search_part(run: _Run, fields, position_bits: int, normal_bits: int, seeds: dict):
    """`huffman._search_frames` of the position tables and (with normals) the normal tables
    of a part's frames, from and into `seeds`."""
    pos = huffman._search_frames(fields[3], run.top.no_absolute_rows, 3, 0,
                                 *huffman.seed_arrays(seeds.get("position")))
    seeds["position"] = _last_table(pos, 16 - position_bits)
    nrm = None
    if run.with_normals:
        nrm = huffman._search_frames(fields[5], fields[6], 2, NORMAL_ABS_EXTRA,
                                     *huffman.seed_arrays(seeds.get("normal")))
        seeds["normal"] = _last_table(nrm, 6 - normal_bits)
    return pos, nrm


def _last_table(found, shift: int) -> huffman.Table:
    """The last frame's Table of a `huffman._search_frames` result (the next search's seed)."""
    costs, counts, tok_abs, tok_n, lengths, _ = found
    if costs.min() < 0:
        raise ValueError("an element fits no token (need_rel and need_abs both -1)")
    m = int(counts[-1])
    return huffman.table_of(tok_abs[-1, :m].copy(), tok_n[-1, :m].copy(), lengths[-1, :m].copy(), shift)


def _rows(found, shift: int) -> list:
    """Per frame of a `huffman._search_frames` result, `_table_rows` of its table."""
    _, counts, tok_abs, tok_n, lengths, _ = found
    return [list(zip(a[:m], n[:m], [shift] * m, length[:m]))
            for m, a, n, length in zip(counts.tolist(), tok_abs.tolist(), tok_n.tolist(), lengths.tolist())]


def _emit_part(run: _Run, fields, tables, position_bits: int, normal_bits: int, part: int):
    """`layout._emit_frames` of a part's frames into the run's buffer for `part`: (buffer,
    bytes per frame, bytes per frame's slot)."""
    top, attrs = run.top, run.attrs
    pos, nrm = tables
    frames = pos[0].shape[0]
    if nrm is None:
        blank = np.zeros((frames, huffman.MAX_TOKENS), np.int64)
        nrm = (None, np.zeros(frames, np.int64), blank, blank, blank, np.zeros((frames, 0), np.int64))
    head, c_tag, c_len, c_n, bound = run.layout_head
    buf = run.scratch.get(("layout", part))
    if buf is None or buf.shape[0] < frames * bound:
        buf = run.scratch[("layout", part)] = np.empty(frames * bound, np.uint8)
    nbytes = layout._emit_frames(buf, head, bound, top.is_ref, top.code, top.ref_index, top.push,
                                      run.with_normals, attrs.ncomp > 0, 16 - position_bits, pos[1], pos[2],
                                      pos[3], pos[4], pos[5], fields[2], 6 - normal_bits, nrm[1], nrm[2], nrm[3],
                                      nrm[4], nrm[5], fields[4], c_tag, c_len, c_n, attrs.tokens,
                                      attrs.components, int(attrs.ncomp))
    return buf, nbytes.tolist(), bound


def _stacked(arrays: list, run: _Run, slot: tuple) -> np.ndarray:
    """The (N, 3) arrays as one C-contiguous (F, N, 3) array; one frame is not copied (a
    million-vertex mesh's copies cost ~15 ms).  Several frames are stacked into the run's
    buffer for `slot`, kept for its next chunk: a fresh array per chunk cost a page fault
    per 4 KB (stacking 24_animation_pointer's baked frames took 0.028-0.037 s of CPU in a
    fresh process, 0.016-0.020 s into kept buffers)."""
    if len(arrays) == 1:
        return np.ascontiguousarray(arrays[0])[np.newaxis]
    first = arrays[0]
    held = run.scratch.get(slot)
    if held is None or held.shape[0] < len(arrays) or held.shape[1:] != first.shape:
        held = run.scratch[slot] = np.empty((len(arrays), *first.shape))
    return np.stack(arrays, out=held[:len(arrays)])


def _chunk_fields(run: _Run, chunk: list, position_bits: int, normal_bits: int, window, winner, part: int = 0):
    """`fields.frame_fields` of a chunk of a run's frames into the run's buffers for `part`; a NaN
    or infinity is an EncodeError."""
    p = _stacked([frame[1] for frame in chunk], run, ("positions", part))
    n = _stacked([frame[2] for frame in chunk], run, ("normals", part)) if run.with_normals else _NO_NORMALS
    grids, centers, scales = _NO_GRIDS
    if chunk[0][4] is not None:
        grids = np.stack([frame[4][0] for frame in chunk])
        centers = np.stack([frame[4][1] for frame in chunk])
        scales = np.array([frame[4][2] for frame in chunk])
    fields = frame_fields(p, n, grids, centers, scales, run.top.vertex, run.top.sent_at, int(position_bits),
                           int(normal_bits), window, winner, *run.buffers(part, len(chunk)))
    bad = int(fields[-1])
    if bad >= 0:
        what = "normals" if bad % 2 else "positions"
        raise EncodeError(f"{what} contain NaN or infinity", code="HW-E-ENCODE-VALUE")
    return fields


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
    def no_absolute_rows(self) -> np.ndarray:
        """`no_absolute` as the one row `huffman._search_frames` takes for all frames."""
        return self.no_absolute.reshape(1, -1)

    @functools.cached_property
    def counts(self) -> tuple[int, int]:
        """(pushes, restarts) for the stats, counted once for all frames."""
        restarts = int((self.code[:len(self.vertex)] <= 1).sum()) if self.buffer_type == BufferType.TRIANGLE else 0
        return int(self.push.sum()), restarts


def _topology(triangles, lines, points, nverts: int, walk_q, lone: bool = True) -> _Topology:
    """Generalized mesh (triangles, ordered by `walk_q`), polylines or points of the stream;
    `lone`: a stream that is not one of an animation's frames (`_block_starts`)."""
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
                     code, is_ref, ref_index, push, sent_at,
                     _block_starts(len(sent_at)) if lone else [0])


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
    ccomp, c_need = sent_deltas(np.ascontiguousarray(qcol), top.vertex, top.sent_at, cshift)
    tables, tokens = huffman.choose_segment_tables(c_need, top.no_absolute, top.starts, k=ncomp,
                                                   shift=cshift, max_n=16 - cshift)
    return _AttributeStream(present, ncomp == 4 and texcoords is None, texcoords is not None, tables, tokens,
                            ccomp, ncomp, bits)


def _finish(run: _Run, k: int, fields, position_bits: int, normal_bits: int, mesh_ms: float,
            seeds: dict) -> EncodedMesh:
    """Frame `k` of a chunk's `fields.frame_fields`: its position and normal tables, the stream's
    layout and its stats.  `seeds` holds the frame before's position and normal tables (the
    token searches start from them, `huffman.choose_segment_tables`) and gets this frame's."""
    t_start = time.perf_counter()
    centers, scales, pcomps, p_needs, n_fields_all, need_rels, need_abss, _ = fields
    top, attrs = run.top, run.attrs
    sent_at = top.sent_at
    pshift = 16 - position_bits
    pcomp = pcomps[k]
    pos_tables, pos_tok = huffman.choose_segment_tables(p_needs[k], top.no_absolute, top.starts, k=3,
                                                        shift=pshift, max_n=position_bits,
                                                        seed=seeds.get("position"))
    seeds["position"] = pos_tables[0][1] if len(pos_tables) == 1 else None
    bnv = run.with_normals
    n_tables = []
    n_tok = np.zeros(0, np.int64)
    n_fields = np.zeros((1, 6), np.int64)      # read by the writer only with normals
    if bnv:
        n_fields = n_fields_all[k]
        n_tables, n_tok = huffman.choose_segment_tables(need_rels[k], need_abss[k], top.starts, k=2,
                                                        shift=6 - normal_bits, max_n=7,
                                                        extra_abs_bits=NORMAL_ABS_EXTRA, seed=seeds.get("normal"))
        seeds["normal"] = n_tables[0][1] if len(n_tables) == 1 else None
    bcv = attrs.ncomp > 0
    t_tables = time.perf_counter()

    prefix, mid_at, mid_off, mid_pieces = layout.table_pieces(bnv, bcv, attrs.cap, attrs.tex, pos_tables,
                                                              attrs.tables, n_tables, sent_at)
    data = layout.write_stream(prefix, mid_at, mid_off, mid_pieces, top.is_ref, top.code, top.ref_index,
                               top.push, bnv, bcv, pos_tables, pos_tok, pcomp, n_tables, n_tok, n_fields,
                               attrs.tables, attrs.tokens, attrs.components, attrs.ncomp)
    t_end = time.perf_counter()

    return _frame_result(run, data, centers[k], scales[k], position_bits, normal_bits,
                         _table_rows(pos_tables), _table_rows(n_tables), (len(pos_tables), len(n_tables)),
                         {"mesh": mesh_ms, "tables": 1e3 * (t_tables - t_start), "write": 1e3 * (t_end - t_tables)})


def _table_rows(segments) -> list:
    """The stats' description of the first segment's table: (absolute, n, shift, tag length) per token."""
    if not segments:
        return []
    table = segments[0][1]
    return [(int(t.absolute), t.n, t.shift, length) for t, length in zip(table.tokens, table.tag_lengths)]


_RUN_STATS = ("vertex_commands", "mesh_references", "pushes", "restarts", "vertex_commands_per_primitive",
              "mesh_references_per_primitive", "dropped_degenerate")


def _frame_result(run: _Run, data: bytes, center, scale, position_bits: int, normal_bits: int,
                  pos_rows: list, n_rows: list, segments: tuple, timings: dict) -> EncodedMesh:
    """The EncodedMesh of one frame's stream: the run's stats plus the frame's."""
    top, attrs = run.top, run.attrs
    present = attrs.present | DataPresent.NORMALS if run.with_normals else attrs.present
    geometry = CompressedGeometry(buffer_type=top.buffer_type, data_present=present, data=data)
    n_prims = top.n_prims
    shared = run.stats
    stats = {key: shared[key] for key in ("buffer_type", "primitives", "triangles", "vertices")}
    stats["bytes"] = len(data)
    stats["bits_per_primitive"] = 8.0 * len(data) / n_prims if n_prims else 0.0
    stats.update((key, shared[key]) for key in _RUN_STATS)
    stats.update({
        "position_bits": int(position_bits),
        "normal_bits": int(normal_bits) if run.with_normals else None,
        "color_bits": attrs.bits,
        "position_quantum": quantum(position_bits, float(scale)),
        "tables": {"position": pos_rows, "color": run.color_rows, "normal": n_rows},
        "table_segments": {"position": segments[0], "color": len(attrs.tables), "normal": segments[1]},
        "timings_ms": timings,
    })
    return EncodedMesh(geometry=geometry, center=np.array(center, dtype=np.float64), scale=float(scale),
                       stats=stats)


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


def _block_starts(count: int) -> list[int]:
    """Where a lone stream's tables may change (spec 12.8, SET_TABLE anywhere): every
    RETABLE_BLOCK sent vertices, at most MAX_BLOCKS blocks.  Blocks of 512 sent vertices let
    fandisk re-table its normals where flat and curved parts alternate (34.52 -> 34.47 bits per
    triangle) and take 0.1-0.6 % off the other fixture meshes (16384: none on most).  An
    animation's frames keep one table per stream: each frame's search starts from the frame
    before's tables, which needs one block (docs/encoder.md "Tables")."""
    block = max(RETABLE_BLOCK, -(-count // MAX_BLOCKS))
    return list(range(0, count, block))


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
