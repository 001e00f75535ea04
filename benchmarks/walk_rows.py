"""Where the row walk's extra vertex commands come from, row by row (diagnostic; not a test).

Runs `meshbuilder_rows._row_walk` (spec 12.3-12.4) instrumented: a copy of meshbuilder_rows.py,
patched at three anchors to record each row's first output vertex, its P and Q lengths
and its Q vertices, is compiled from a temporary file.  Prints, per mesh: rows by Q
length and by the BFS-level span of Q (radial rows cross the levels, flat rows follow
one), with new and re-sent vertices, restarts and sends per triangle of each class, and
the kinds of restarts (row starts, ears, resumes after an ear, other strip breaks).
docs/encoder.md "Known limits" (session 5) quotes its numbers.

    python benchmarks/walk_rows.py [mesh-name-part ...]
"""

from __future__ import annotations

import importlib.util
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_codec import load_meshes  # noqa: E402

from hwtool.compress import meshbuilder_buffer, meshbuilder_graph, meshbuilder_rows  # noqa: E402

_PATCHES = [
    ("def _row_walk(tris, n, row_cap):", "def _row_walk(tris, n, row_cap, rowstart, info, qlist):"),
    ("            ck[12] = sent\n", "            ck[12] = sent\n            rowstart[cur_row] = nout\n"),
    ("            q_start = nrow\n            left_ptr = p_start\n",
     "            q_start = nrow\n            left_ptr = p_start\n            rowstart[cur_row] = nout\n"),
    ("            if nrow > q_start:          # the row just built becomes P\n",
     "            if nrow > q_start:          # the row just built becomes P\n"
     "                info[cur_row, 0] = p_end - p_start\n"
     "                info[cur_row, 1] = nrow - q_start\n"
     "                for ii in range(min(nrow - q_start, 16)):\n"
     "                    qlist[cur_row, ii] = rowlist[q_start + ii]\n"),
]


def instrumented_walk():
    src = Path(meshbuilder_rows.__file__).read_text()
    src = src.replace("from .aot import entry, njit", "from numba import njit\n\n\ndef entry(f):\n    return f")
    src = src.replace("from .meshbuilder_graph", "from hwtool.compress.meshbuilder_graph")
    src = src.replace("from .meshbuilder_buffer", "from hwtool.compress.meshbuilder_buffer")
    for old, new in _PATCHES:
        if old not in src:
            raise SystemExit(f"meshbuilder_rows.py changed: anchor not found: {old.strip()!r}")
        src = src.replace(old, new)
    path = Path(tempfile.mkdtemp()) / "meshbuilder_rows_instrumented.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("meshbuilder_rows_instrumented", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module._row_walk


def analyse(name, f, n, walk):
    T = len(f)
    off, lst = meshbuilder_graph._incidence(f, n, np.arange(T))
    level = meshbuilder_graph._levels(f, n, off, lst)[0]
    rowstart = np.full(3 * T + 16, -1, np.int64)
    info = np.full((3 * T + 16, 2), -1, np.int64)
    qlist = np.full((3 * T + 16, 16), -1, np.int64)
    vert, code = walk(f, np.int64(n), np.int64(14), rowstart, info, qlist)
    is_ref = meshbuilder_buffer.assign_buffer(vert, np.int32(n))[0]
    first = np.zeros(len(vert), bool)
    seen = np.zeros(n, bool)
    for i in np.flatnonzero(~is_ref):
        if not seen[vert[i]]:
            first[i] = seen[vert[i]] = True
    rows = np.flatnonzero(rowstart >= 0)
    bounds = np.r_[rowstart[rows], len(vert)]
    stats = []
    for r, a, b in zip(rows, bounds[:-1], bounds[1:]):
        restarts = int((code[a:b] <= 1).sum())
        q = qlist[r][qlist[r] >= 0]
        span = int(np.ptp(level[q])) if len(q) else -1
        stats.append((info[r, 1], span, first[a:b].sum(), (~is_ref[a:b] & ~first[a:b]).sum(),
                      restarts, (b - a) - 2 * restarts))
    s = np.array(stats)
    qlen, span, new, resent, rest, tri = s.T
    print(f"{name}: {T} triangles, {len(s)} rows, sends/tri {(~is_ref).sum() / T:.4f}, "
          f"BFS levels {level.max() + 1}")
    classes = [("Q 14", qlen >= 14), ("Q 12-13", (qlen >= 12) & (qlen < 14)),
               ("Q 8-11", (qlen >= 8) & (qlen < 12)), ("Q < 8", (qlen >= 0) & (qlen < 8)),
               ("span >= 10", span >= 10), ("span 5-9", (span >= 5) & (span < 10)),
               ("span 0-4", (span >= 0) & (span <= 4) & (qlen >= 10))]
    for label, m in classes:
        if m.sum():
            print(f"  {label:10s} rows {m.sum():6d}  triangles {tri[m].sum() / T:5.3f}  new/row "
                  f"{new[m].mean():5.2f}  re-sent/row {resent[m].mean():4.2f}  restarts/row "
                  f"{rest[m].mean():4.2f}  sends/tri {(new[m] + resent[m]).sum() / max(tri[m].sum(), 1):.4f}")
    starts = set(rowstart[rows].tolist())
    ri = np.flatnonzero(code <= 1)
    length = np.diff(np.r_[ri, len(code)])
    at_row = np.array([i in starts for i in ri])
    ear = (length == 3) & ~at_row
    resume = np.r_[False, length[:-1] == 3] & ~ear & ~at_row
    other = ~at_row & ~ear & ~resume
    print(f"  restarts/tri: row starts {at_row.sum() / T:.4f}, ears {ear.sum() / T:.4f}, "
          f"resumes {resume.sum() / T:.4f}, other strip breaks {other.sum() / T:.4f}")


def main(argv):
    walk = instrumented_walk()
    meshes = load_meshes(Path("/work/shared/fixtures/meshes"))
    for name, (v, f, _) in meshes.items():
        if argv and not any(a in name for a in argv):
            continue
        analyse(name, np.ascontiguousarray(f, dtype=np.int32), len(v), walk)


if __name__ == "__main__":
    main(sys.argv[1:])
