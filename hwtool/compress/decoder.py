"""Decoding compressed geometry to numpy arrays (spec 12.9-12.12; compressed-geometry.md).

`decode(cg)` runs the numba kernel of `decode_kernel` over the stream and
returns a `DecodedGeometry`: distinct output vertices (positions in the
normalized cube, normals, colors or texture coordinates) and triangle, line or
point indices in decode order.  Triangles are counter-clockwise front faces in
Java 3D's orientation.  A mesh-buffer reference that yields exactly the
referenced vertex (same normal, color) reuses its index, so a well-built stream
decodes to an indexed mesh; `vertex_order` lists the vertex of every
VERTEX/MESH_BUFFER_REFERENCE in decode order (Java 3D's vertex log), and
`events=True` adds a readable per-vertex event list for debugging.

HoloWeb's extra state bits (spec 12.4, 12.12.3; ARCHITECTURE.md "Geometry"):
`rnt` replicates the normal of the vertex completing a triangle over the whole
triangle and `rct` does the same for its color (flat shading); both make
corner copies where the corner's own value differs.  `tex` makes the color
slot carry texture coordinates: u, v in place of r, g (b unused), as s.15
values (texcoord = value / 32768).

Malformed streams raise FormatError with the bit offset (`where="bit N"`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import FormatError, LimitError, at_bit
from ..model.geometry import BufferType, CompressedGeometry
from .normals import normal_table

# kernel status -> (HwError code, message)
ERRORS = {
    1: ("HW-E-CG-TRUNCATED", "compressed geometry ends inside a command"),
    2: ("HW-E-CG-TABLE", "SET_TABLE names table 3 (only 0 position, 1 color, 2 normal exist)"),
    3: ("HW-E-CG-UNDEFINED-TAG", "subcommand uses a Huffman table entry that was never set"),
    4: ("HW-E-CG-NORMAL", "normal outside the table (u + v > 64, both wraps negative, "
                          "or a relative step out of a special normal)"),
    5: ("HW-E-CG-SHORT-STRIP", "triangle strip ends with fewer than three vertices"),
    6: ("HW-E-CG-TABLE-ENTRY", "Huffman table entry shifts by more than its data length"),
    7: ("HW-E-CG-EMPTY-SLOT", "mesh buffer reference to a slot nothing was pushed into"),
    9: ("HW-E-CG-SHORT-POSITION", "position subcommand shorter than 3 bits (no room for rep/mbp; "
                                  "Java 3D fails on it too)"),
}

SUPPORTED_MAJOR, SUPPORTED_MINOR = 1, 0


class VertexEvent(NamedTuple):
    """One output vertex of the generalized strip, before triangle assembly."""

    index: int
    bit: int                  # header offset of the VERTEX / MESH_BUFFER_REFERENCE (-1: implicit)
    kind: str                 # "vertex" or "ref"
    rep: int                  # replacement code 0..3
    mbp_or_index: int         # push bit (vertex) or buffer index (reference)
    vertex: int               # index into the DecodedGeometry vertex arrays
    position: tuple[int, int, int]          # s.15
    normal: tuple[int, int, int, int]       # (sextant, octant, u, v)
    color: tuple[int, int, int, int]        # s.15 (r, g, b, a) or (u, v, -, -) under tex


@dataclass
class DecodedGeometry:
    positions: np.ndarray                     # (N, 3) float64, normalized cube
    triangles: np.ndarray                     # (T, 3) int32, CCW front faces, decode order
    lines: np.ndarray                         # (L, 2) int32
    points: np.ndarray                        # (P,) int32
    normals: np.ndarray | None = None         # (N, 3) float64
    colors: np.ndarray | None = None          # (N, 3 or 4) float64
    texcoords: np.ndarray | None = None       # (N, 2) float64
    positions_fixed: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int32))
    normal_codes: np.ndarray | None = None    # (N, 4) int32 (sextant, octant, u, v)
    colors_fixed: np.ndarray | None = None    # (N, 4) int32 s.15 (also texcoords under tex)
    vertex_order: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    replacement_codes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    bits_used: int = 0
    events: list[VertexEvent] | None = None

    @property
    def vertex_count(self) -> int:
        return len(self.positions)


def replicate_over_triangles(vpos, vnrm, vcol, vflag, tris, tri_mode):
    """rnt / rct (spec 12.12.3): give the other two corners of each such triangle the
    normal / color of the vertex that completed it, as new vertices where they differ."""
    rnt = (tri_mode & 1) != 0
    rct = (tri_mode & 2) != 0
    last = np.where((tri_mode & 4) != 0, 0, 2)          # corner of the completing vertex
    rows = np.arange(len(tris))
    done = tris[rows, last]
    tris = tris.copy()
    pieces = [vpos], [vnrm], [vcol], [vflag]
    count = len(vpos)
    for corner in range(3):
        src = tris[:, corner]
        new_n = np.where(rnt[:, None], vnrm[done], vnrm[src])
        new_c = np.where(rct[:, None], vcol[done], vcol[src])
        change = (corner != last) & ((new_n != vnrm[src]).any(1) | (new_c != vcol[src]).any(1))
        idx = np.nonzero(change)[0]
        if not len(idx):
            continue
        key = np.concatenate([vpos[src[idx]], new_n[idx], new_c[idx], vflag[src[idx], None]], axis=1)
        uniq, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
        take = src[idx][first]
        pieces[0].append(vpos[take])
        pieces[1].append(new_n[idx][first])
        pieces[2].append(new_c[idx][first])
        pieces[3].append(vflag[take])
        tris[idx, corner] = count + inverse.reshape(-1)
        count += len(uniq)
    return (*(np.concatenate(p) for p in pieces), tris)


def _kernel():
    from . import decode_kernel
    return decode_kernel


def check_version(version) -> None:
    """Java 3D accepts major < 1, or major 1 with minor 0 (section 11.5)."""
    major, minor = int(version[0]), int(version[1])
    if major > SUPPORTED_MAJOR or (major == SUPPORTED_MAJOR and minor > SUPPORTED_MINOR):
        raise FormatError(f"compressed geometry version {major}.{minor}.{version[2]} is newer than 1.0",
                          code="HW-E-CG-VERSION")


# Output vertices a stream may decode to (hwtool.options.Limits.max_vertices by default);
# each costs about 70 bytes while decoding.
DEFAULT_MAX_VERTICES = 100_000_000


def decode(cg: CompressedGeometry, events: bool = False,
           max_vertices: int = DEFAULT_MAX_VERTICES) -> DecodedGeometry:
    """Decode a Geom's compressed geometry (spec 12.12)."""
    check_version(cg.version)
    return decode_bytes(cg.data, int(cg.buffer_type), events=events, max_vertices=max_vertices)


def decode_bytes(data: bytes, buffer_type: int = BufferType.TRIANGLE, events: bool = False,
                 max_vertices: int = DEFAULT_MAX_VERTICES) -> DecodedGeometry:
    """Decode a raw stream of the given buffer type (0 points, 1 lines, 2 triangles).

    More than `max_vertices` vertex events raise LimitError (HW-E-LIMIT-VERTICES)."""
    if int(buffer_type) not in (0, 1, 2):
        raise FormatError(f"unknown buffer type {int(buffer_type)}", code="HW-E-CG-BUFFER-TYPE")
    raw = np.frombuffer(bytes(data), dtype=np.uint8)
    padded = np.zeros(raw.size + 8, dtype=np.uint8)
    padded[:raw.size] = raw
    kernel = _kernel()
    nbits = 8 * raw.size
    # A first guess at the output size keeps allocation small; rare dense streams run again.
    result = kernel.decode_stream(padded, nbits, int(buffer_type), min(nbits // 20 + 64, max_vertices))
    if result[0] == kernel.E_CAPACITY:
        cap = min(kernel.max_events(nbits), max_vertices)
        result = kernel.decode_stream(padded, nbits, int(buffer_type), cap)
        if result[0] == kernel.E_CAPACITY:
            raise LimitError(f"compressed geometry decodes to more than {max_vertices} vertices",
                             code="HW-E-LIMIT-VERTICES", where=at_bit(int(result[1])))
    (status, err_bit, flags, ev_bit, ev_kind, ev_rep, ev_aux, ev_vertex,
     vpos, vnrm, vcol, vflag, tris, tri_mode, lines, points) = result
    if status:
        code, message = ERRORS[int(status)]
        raise FormatError(message, code=code, where=at_bit(int(err_bit)))
    if (tri_mode & 3).any():
        vpos, vnrm, vcol, vflag, tris = replicate_over_triangles(vpos, vnrm, vcol, vflag, tris, tri_mode)
    normal_seen, color_plain_seen, tex_seen, cap_seen, bits_used = (int(f) for f in flags)
    out = DecodedGeometry(positions=vpos.astype(np.float64) / 32768.0, triangles=tris, lines=lines,
                          points=points, positions_fixed=vpos, vertex_order=ev_vertex,
                          replacement_codes=ev_rep, bits_used=bits_used)
    if normal_seen:
        out.normal_codes = vnrm
        out.normals = _kernel().unfold_normals(normal_table(), vnrm)
    if color_plain_seen or tex_seen:
        out.colors_fixed = vcol
        is_tex = (vflag & 1) != 0
        if color_plain_seen:
            colors = vcol[:, :4 if cap_seen else 3].astype(np.float64) / 32768.0
            colors[is_tex] = np.nan
            out.colors = colors
        if tex_seen:
            uv = vcol[:, :2].astype(np.float64) / 32768.0
            uv[~is_tex] = np.nan
            out.texcoords = uv
    if events:
        out.events = [
            VertexEvent(i, int(ev_bit[i]), "vertex" if ev_kind[i] == 0 else "ref", int(ev_rep[i]),
                        int(ev_aux[i]), int(v), tuple(int(c) for c in vpos[v]),
                        tuple(int(c) for c in vnrm[v]), tuple(int(c) for c in vcol[v]))
            for i, v in enumerate(ev_vertex)]
    return out
