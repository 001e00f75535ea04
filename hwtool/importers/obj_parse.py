"""OBJ statements to arrays: the lexical layer (shared with MTL) and `parse_obj`.

Why apart from the scene assembly in `obj`: this is the part that must be fast
and frugal on files of millions of statements (numbers and face corners stay
text until a block of them is converted by numpy at once, see `_Numbers` and
`_resolve_faces`) and exact in its errors (line:column of the first bad
statement); what the parsed file means as a scene is `obj.to_source`.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import FormatError, LimitError, at_line


@dataclasses.dataclass
class Bucket:
    """Everything of one (object, group, material), in file order."""

    object_name: str
    group_name: str
    material: str
    face_sizes: list[int] = dataclasses.field(default_factory=list)
    face_lines: list[int] = dataclasses.field(default_factory=list)
    face_tokens: list[str] = dataclasses.field(default_factory=list)  # corners as written
    face_counts: list[int] = dataclasses.field(default_factory=list)  # (#v, #vt, #vn) per face
    corners: np.ndarray | None = None  # (C, 3) v, vt, vn indices (-1: none), after parsing
    corner_parts: list[np.ndarray] = dataclasses.field(default_factory=list)  # resolved while parsing
    resolved_faces: int = 0  # faces before this one are in corner_parts (`_flush_faces`)
    line_sizes: list[int] = dataclasses.field(default_factory=list)
    line_corners: list[int] = dataclasses.field(default_factory=list)
    line_lines: list[int] = dataclasses.field(default_factory=list)
    points: list[int] = dataclasses.field(default_factory=list)
    point_lines: list[int] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class ObjData:
    """The parsed statements of an OBJ file (indices 0-based, resolved)."""

    positions: np.ndarray
    colors: np.ndarray | None
    texcoords: np.ndarray
    normals: np.ndarray
    buckets: list[Bucket]
    mtllibs: list[tuple[str, int]]  # (name as written, line)
    objects: list[str]  # object names in order of first use
    ignored: dict[str, int]  # statement keyword -> count, for one info line


def decode_text(data: bytes) -> str:
    """OBJ/MTL bytes to text: UTF-8 (with or without BOM), UTF-16 with BOM, else Latin-1."""
    if data.startswith(b"\xef\xbb\xbf"):
        return data[3:].decode("utf-8", errors="replace")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        return data.decode("utf-16", errors="replace")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def logical_lines(text: str):
    """(line number, stripped content) with comments removed and `\\` continuations joined."""
    if "\\" not in text:  # the common case, without the continuation bookkeeping
        for number, raw in enumerate(text.splitlines(), 1):
            if "#" in raw:
                raw = raw.split("#", 1)[0]
            if raw and not raw.isspace():
                yield number, raw
        return
    pending = ""
    start = 0
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0] if "#" in raw else raw
        line = line.strip()
        if line.endswith("\\"):
            if not pending:
                start = number
            pending += line[:-1] + " "
            continue
        if pending:
            line = (pending + line).strip()
            pending = ""
            if line:
                yield start, line
        elif line:
            yield number, line
    if pending.strip():
        yield start, pending.strip()


def parse_floats(tokens: list[str], line: int, what: str) -> list[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not is_float(t))
        raise FormatError(f"'{what}' has a value that is not a number: {bad!r}",
                          code="HW-E-OBJ-NUMBER", where=at_line(line, 1)) from None


def is_float(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


_KINDS = ("vertex", "texture coordinate", "normal")


def _index(token: str, count: int, line: int, kind: str) -> int:
    """One 1-based (or negative, relative) OBJ index to 0-based, checked."""
    try:
        i = int(token)
    except ValueError:
        raise FormatError(f"bad {kind} index {token!r}", code="HW-E-OBJ-INDEX",
                          where=at_line(line, 1)) from None
    if i < 0:
        i += count  # relative: -1 is the last one defined so far
        if i < 0:
            raise FormatError(f"relative {kind} index {token} points before the first {kind}",
                              code="HW-E-OBJ-INDEX", where=at_line(line, 1))
        return i
    if i == 0:
        raise FormatError(f"{kind} index 0 (OBJ indices start at 1)", code="HW-E-OBJ-INDEX",
                          where=at_line(line, 1))
    if i > 2**62:  # beyond int64, so beyond any file; smaller ones are range-checked later
        raise FormatError(f"{kind} index {token} is out of range", code="HW-E-OBJ-INDEX",
                          where=at_line(line, 1))
    return i - 1


def _corner(token: str, counts, line: int) -> tuple[int, int, int]:
    """`v`, `v/t`, `v//n` or `v/t/n` to 0-based (v, t, n), -1 where absent."""
    parts = token.split("/")
    if len(parts) > 3 or not parts[0]:
        raise FormatError(f"bad face corner {token!r}", code="HW-E-OBJ-INDEX", where=at_line(line, 1))
    v = _index(parts[0], counts[0], line, _KINDS[0])
    t = _index(parts[1], counts[1], line, _KINDS[1]) if len(parts) > 1 and parts[1] else -1
    n = _index(parts[2], counts[2], line, _KINDS[2]) if len(parts) > 2 and parts[2] else -1
    return v, t, n


FLUSH_CORNERS = 1 << 18  # corner tokens a bucket holds as text before they are converted


def _flush_faces(b: Bucket) -> None:
    """Convert the bucket's pending face corners now (a Python string per corner costs about 60
    bytes: a file of huge faces would hold them all); the bucket keeps the (C, 3) array."""
    b.corner_parts.append(_resolve_faces(b))
    b.face_tokens = []
    b.resolved_faces = len(b.face_sizes)


def _all_corners(b: Bucket) -> np.ndarray:
    """Every face corner of the bucket as (C, 3) 0-based indices, once parsing is done."""
    _flush_faces(b)
    parts, b.corner_parts = b.corner_parts, []
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _resolve_faces(b: Bucket) -> np.ndarray:
    """The bucket's pending face corners (faces from `b.resolved_faces` on) as (C, 3) 0-based
    indices.

    Faces are kept as text while parsing and converted here: when every corner
    has the same form (the usual case) numpy converts them all at once, which is
    what makes large files fast; anything irregular goes corner by corner, so
    its error names the exact line.
    """
    tokens = b.face_tokens
    n = len(tokens)
    if n == 0:
        return np.zeros((0, 3), dtype=np.int64)
    first = b.resolved_faces
    sizes = np.asarray(b.face_sizes[first:], dtype=np.int64)
    per_face = np.asarray(b.face_counts[3 * first:], dtype=np.int64).reshape(-1, 3)
    fast = _fast_corners(tokens)
    if fast is None:
        counts = np.repeat(per_face, sizes, axis=0)
        out = np.empty((n, 3), dtype=np.int64)
        face = np.repeat(np.arange(len(sizes)), sizes)
        for k, token in enumerate(tokens):
            out[k] = _corner(token, counts[k], b.face_lines[first + face[k]])
        return out
    raw, present = fast
    out = np.full((n, 3), -1, dtype=np.int64)
    for axis, column in zip([a for a in range(3) if present[a]], range(raw.shape[1])):
        i = raw[:, column]
        counts = np.repeat(per_face[:, axis], sizes)   # one column at a time: 8 bytes a corner
        bad = np.nonzero((i == 0) | (i + counts < 0))[0]
        if len(bad):  # let the exact path phrase the error for that corner
            k = int(bad[0])
            face = int(np.searchsorted(np.cumsum(sizes), k, side="right"))
            _corner(tokens[k], per_face[face], b.face_lines[first + face])
        out[:, axis] = np.where(i < 0, i + counts, i - 1)
    return out


def _fast_corners(tokens: list[str]):
    """(raw ints (C, k): the k of v/t/n present, in that order; which are present) when all corners
    share one form, else None."""
    slashes = np.fromiter(map(str.count, tokens, ["/"] * len(tokens)), dtype=np.int64, count=len(tokens))
    k = int(slashes[0])
    if k > 2 or np.any(slashes != k):
        return None
    joined = " ".join(tokens)
    doubles = joined.count("//")
    if k == 2 and doubles == len(tokens):
        form, text = (True, False, True), joined.replace("//", " ")
    elif doubles == 0:
        form, text = ((True, False, False), (True, True, False), (True, True, True))[k], joined
        text = text.replace("/", " ")
    else:
        return None
    del joined
    # numpy's text parser reads the integers without a Python string per corner; it stops at
    # the first token that is not an integer and saturates ones beyond int64: then the slow path
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            values = np.fromstring(text, dtype=np.int64, sep=" ")
        except ValueError:
            return None
    del text
    width = sum(form)
    edge = np.iinfo(np.int64)
    if values.size != width * len(tokens) or np.any((values == edge.max) | (values == edge.min)):
        return None
    return values.reshape(-1, width), form


def _numeric_rows(rows: list[list[str]], lines: list[int], what: str, least: int,
                  most: int) -> np.ndarray:
    """(N, most) floats of `v`/`vt`/`vn` statements (missing trailing values 0).

    Rows are grouped by length and converted by numpy in one go; a statement with
    too few numbers, or a token that is not a number, is a FormatError at its line.
    """
    out = np.zeros((len(rows), most), dtype=np.float64)
    if not rows:
        return out
    widths = np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))
    short = np.nonzero(widths < least)[0]
    if len(short):
        k = int(short[0])
        raise FormatError(f"'{what}' needs {least} value(s), has {widths[k]}",
                          code="HW-E-OBJ-VERTEX", where=at_line(lines[k], 1))
    for width in np.unique(widths):
        idx = np.nonzero(widths == width)[0]
        take = min(int(width), most)
        try:
            if len(idx) == len(rows) and take == width:  # one shape throughout: no copies
                block = np.array(rows, dtype=np.float64)
            else:
                block = np.array([rows[i][:take] for i in idx.tolist()], dtype=np.float64)
        except ValueError:
            for i in idx:  # find the first bad one for the message
                parse_floats(rows[i], lines[i], what)
            raise
        out[idx, :take] = block
    return out


FLUSH_ROWS = 1 << 16  # `v`/`vt`/`vn` statements held as text before they are converted


class _Numbers:
    """The rows of one numeric statement kind (`v`, `vt`, `vn`), converted `FLUSH_ROWS` at a time.

    A row held as text (a list of number strings and its line number) costs about 290 bytes for
    `v x y z`; converted, 8 bytes a number.  `cap`: at most that many rows (`Limits.max_vertices`),
    checked at each conversion, so a hostile file is refused before it fills memory."""

    def __init__(self, what: str, least: int, most: int, cap: int | None = None):
        self.what, self.least, self.most, self.cap = what, least, most, cap
        self.rows: list[list[str]] = []  # the hot loop appends to these very lists
        self.lines: list[int] = []
        self.blocks: list[np.ndarray] = []
        self.widths: list[np.ndarray] = []
        self.done = 0  # rows converted

    def flush(self) -> int:
        """Convert the pending rows; returns how many rows there are in all."""
        rows, lines = self.rows, self.lines
        if rows:
            if self.cap is not None and self.done + len(rows) > self.cap:
                raise LimitError(f"more than {self.cap} vertices", code="HW-E-LIMIT-VERTICES",
                                 where=at_line(lines[self.cap - self.done], 1))
            block = _numeric_rows(rows, lines, self.what, self.least, self.most)
            if self.what == "v" and not np.all(np.isfinite(block[:, :3])):
                bad = int(np.argwhere(~np.isfinite(block[:, :3]))[0][0])
                raise FormatError(f"vertex {self.done + bad + 1} has a non-finite coordinate",
                                  code="HW-E-OBJ-VERTEX", where=at_line(lines[bad], 1))
            self.blocks.append(block)
            self.widths.append(np.fromiter(map(len, rows), dtype=np.int64, count=len(rows)))
            self.done += len(rows)
            rows.clear()
            lines.clear()
        return self.done

    def values(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows (N, most) with missing trailing values 0, numbers per row (N,))."""
        self.flush()
        blocks, widths, self.blocks, self.widths = self.blocks, self.widths, [], []
        if not blocks:
            return np.zeros((0, self.most)), np.zeros(0, dtype=np.int64)
        if len(blocks) == 1:
            return blocks[0], widths[0]
        return np.concatenate(blocks), np.concatenate(widths)


def parse_obj(text: str, diag: Diagnostics, max_vertices: int) -> ObjData:
    """Parse OBJ statements (spec-free: the de-facto Wavefront format) into `ObjData`."""
    # numbers stay text until FLUSH_ROWS of a kind are pending: numpy converts them at once
    verts, uvs, norms = _Numbers("v", 3, 7, max_vertices), _Numbers("vt", 1, 3), _Numbers("vn", 3, 3)
    pos, tex, nrm = verts.rows, uvs.rows, norms.rows
    pos_lines, tex_lines, nrm_lines = verts.lines, uvs.lines, norms.lines
    nv = nt = nn = 0  # rows of each kind converted (`_Numbers.flush`)
    buckets: dict[tuple[str, str, str], Bucket] = {}
    mtllibs: list[tuple[str, int]] = []
    objects: dict[str, None] = {}  # ordered set: a list's `in` made 100,000 `o` lines quadratic
    ignored: dict[str, int] = {}
    obj_name, group_name, material = "", "", ""
    bucket = None

    def current() -> Bucket:
        """The bucket of the current (object, group, material); o/g/usemtl reset `bucket`."""
        nonlocal bucket
        key = (obj_name, group_name, material)
        bucket = buckets.get(key)
        if bucket is None:
            bucket = buckets[key] = Bucket(*key)
            objects.setdefault(obj_name)
        return bucket

    add_pos, add_pos_line = pos.append, pos_lines.append  # the hot loop: names bound once
    for line, content in logical_lines(text):
        tokens = content.split()
        key = tokens[0]
        if key == "v":
            add_pos(tokens[1:])
            add_pos_line(line)
            if len(pos) >= FLUSH_ROWS:
                nv = verts.flush()
        elif key == "f" or key == "fo":  # fo: the old spelling
            b = bucket or current()
            b.face_tokens += tokens[1:]
            b.face_sizes.append(len(tokens) - 1)
            b.face_lines.append(line)
            b.face_counts += (nv + len(pos), nt + len(tex), nn + len(nrm))
            if len(b.face_tokens) >= FLUSH_CORNERS:
                _flush_faces(b)
        elif key == "vt":
            tex.append(tokens[1:])
            tex_lines.append(line)
            if len(tex) >= FLUSH_ROWS:
                nt = uvs.flush()
        elif key == "vn":
            nrm.append(tokens[1:])
            nrm_lines.append(line)
            if len(nrm) >= FLUSH_ROWS:
                nn = norms.flush()
        elif key == "l":
            args = tokens[1:]
            b = bucket or current()
            counts = (nv + len(pos), nt + len(tex), nn + len(nrm))
            for token in args:
                b.line_corners.append(_corner(token, counts, line)[0])
            b.line_sizes.append(len(args))
            b.line_lines.append(line)
        elif key == "p":
            b = bucket or current()
            for token in tokens[1:]:
                b.points.append(_index(token.split("/")[0], nv + len(pos), line, _KINDS[0]))
                b.point_lines.append(line)
        elif key == "o":
            obj_name, group_name, bucket = " ".join(tokens[1:]), "", None
        elif key == "g":
            group_name, bucket = " ".join(tokens[1:]), None
        elif key == "usemtl":
            material, bucket = " ".join(tokens[1:]), None
        elif key == "mtllib":
            mtllibs.append((content[len("mtllib"):].strip(), line))
        else:
            ignored[key] = ignored.get(key, 0) + 1

    v, widths = verts.values()
    positions = v[:, :3].copy()
    colors = None
    if np.any(widths >= 6):
        # x y z r g b, or x y z w r g b; vertices without a colour are white
        colors = np.where((widths == 7)[:, None], v[:, 4:7], v[:, 3:6])
        colors[widths < 6] = 1.0
        if colors.max(initial=0.0) > 1.0:
            colors = colors / 255.0
            diag.warn("HW-W-OBJ-COLOR-RANGE", "vertex colours above 1 read as 0..255 and divided by 255")
        colors = np.clip(np.nan_to_num(colors, nan=1.0), 0.0, 1.0)
    del v
    texcoords = uvs.values()[0][:, :2].copy()
    normals = norms.values()[0]
    for name, arr in (("texture coordinates", texcoords), ("normals", normals)):
        if not np.all(np.isfinite(arr)):
            diag.warn("HW-W-OBJ-NONFINITE", f"non-finite {name} replaced by 0")
            arr[~np.isfinite(arr)] = 0.0
    for b in buckets.values():
        b.corners = _all_corners(b)
        b.face_counts = []
    data = ObjData(positions, colors, texcoords, normals, list(buckets.values()), mtllibs,
                   list(objects), ignored)
    _check_forward_indices(data, diag)
    return data


def _check_forward_indices(data: ObjData, diag: Diagnostics) -> None:
    """Positive indices may name a later element while parsing; at the end all must exist.

    A vertex index out of range is an error.  Texture-coordinate and normal indices out of
    range (e.g. `f 1/1/1` in a file without `vn`, as OpenSubdiv's test files have) drop that
    attribute for the whole file with a warning: the faces themselves are still right.
    """
    counts = (len(data.positions), len(data.texcoords), len(data.normals))
    kinds = _KINDS
    dropped: set[int] = set()
    for b in data.buckets:
        if len(b.corners):
            c = b.corners
            for axis in range(3):
                bad = np.nonzero(c[:, axis] >= counts[axis])[0]
                if not len(bad):
                    continue
                face = int(np.searchsorted(np.cumsum(b.face_sizes), bad[0], side="right"))
                where = at_line(b.face_lines[face], 1)
                message = (f"{kinds[axis]} index {c[bad[0], axis] + 1} is out of range "
                           f"(the file has {counts[axis]})")
                if axis == 0:
                    raise FormatError(message, code="HW-E-OBJ-INDEX", where=where)
                if axis not in dropped:
                    diag.warn("HW-W-OBJ-INDEX", f"{message}; {kinds[axis]}s of the file ignored",
                              where=where)
                    dropped.add(axis)
        for values, sizes, lines in ((b.line_corners, b.line_sizes, b.line_lines),
                                     (b.points, None, b.point_lines)):
            if not values:
                continue
            v = np.asarray(values, dtype=np.int64)
            bad = np.nonzero(v >= counts[0])[0]
            if len(bad):
                k = bad[0] if sizes is None else int(np.searchsorted(np.cumsum(sizes), bad[0],
                                                                    side="right"))
                raise FormatError(f"vertex index {v[bad[0]] + 1} is out of range "
                                  f"(the file has {counts[0]})", code="HW-E-OBJ-INDEX",
                                  where=at_line(lines[k], 1))
    for axis in dropped:
        for b in data.buckets:
            b.corners[:, axis] = -1
