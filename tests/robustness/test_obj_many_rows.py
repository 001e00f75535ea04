"""OBJ files with more `v`/`vt`/`vn` statements than one conversion holds (`obj_parse.FLUSH_ROWS`).

The parser converts each kind of numeric statement FLUSH_ROWS rows at a time instead of holding
every row as text (~290 bytes a vertex) to the end; relative indices, colours, errors and the
vertex cap must come out as if the file were read in one piece.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.errors import FormatError, LimitError
from hwtool.importers import obj_parse

ROWS = obj_parse.FLUSH_ROWS + 100


def _parse(text: str, max_vertices: int = 10**8):
    return obj_parse.parse_obj(text, Diagnostics(echo=False), max_vertices)


def _vertices(n: int, colored_from: int | None = None) -> list[str]:
    out = []
    for k in range(n):
        rgb = f" {k % 7 / 7:.4f} 0.5 1" if colored_from is not None and k >= colored_from else ""
        out.append(f"v {k} {k % 13} {-k}{rgb}")
    return out


def test_rows_past_a_conversion_keep_their_values_and_relative_indices():
    """Colours only on vertices of the second block (the first ones white), vt/vn past a block,
    and a face whose relative indices count every earlier row."""
    lines = _vertices(ROWS, colored_from=ROWS - 50)
    lines += [f"vt {k / ROWS:.6f} 0.25" for k in range(ROWS)]
    lines += [f"vn 0 0 {1 + k % 3}" for k in range(ROWS)]
    lines += ["f -1/-1/-1 -2/-2/-2 -3/-3/-3", f"f 1/1/1 {ROWS}/{ROWS}/{ROWS} 2/2/2"]
    data = _parse("\n".join(lines) + "\n")
    k = np.arange(ROWS)
    assert np.array_equal(data.positions, np.stack([k, k % 13, -k], axis=1).astype(float))
    assert data.colors is not None and np.all(data.colors[:ROWS - 50] == 1.0)
    assert np.allclose(data.colors[ROWS - 50:, 0], np.round((k[ROWS - 50:] % 7) / 7, 4))
    assert np.allclose(data.texcoords[:, 0], np.round(k / ROWS, 6)) and np.all(data.texcoords[:, 1] == 0.25)
    assert np.array_equal(data.normals[:, 2], 1 + k % 3)
    (bucket,) = data.buckets
    last = ROWS - 1
    assert bucket.corners.tolist() == [[last] * 3, [last - 1] * 3, [last - 2] * 3, [0] * 3, [last] * 3, [1] * 3]


def test_errors_in_a_later_block_name_their_own_vertex_and_line():
    lines = _vertices(ROWS)
    lines[ROWS - 3] = "v 1 nan 2"
    with pytest.raises(FormatError) as info:
        _parse("\n".join(lines) + "\n")
    assert info.value.code == "HW-E-OBJ-VERTEX" and f"vertex {ROWS - 2} " in str(info.value)
    assert f"at {ROWS - 2}:1" in str(info.value)
    lines[ROWS - 3] = "v 1 x 2"
    with pytest.raises(FormatError) as info:
        _parse("\n".join(lines) + "\n")
    assert info.value.code == "HW-E-OBJ-NUMBER" and f"at {ROWS - 2}:" in str(info.value)


@pytest.mark.parametrize("cap", [1000, obj_parse.FLUSH_ROWS + 10])
def test_the_vertex_cap_names_the_first_vertex_past_it(cap):
    """Checked when a block is converted and at the end: before the numbers pile up."""
    with pytest.raises(LimitError) as info:
        _parse("\n".join(_vertices(ROWS)) + "\n", max_vertices=cap)
    assert f"more than {cap} vertices" in str(info.value) and f"at {cap + 1}:1" in str(info.value)
    assert info.value.code == "HW-E-LIMIT-VERTICES"          # as glTF and USD say it
    assert len(_parse("\n".join(_vertices(ROWS)) + "\n", max_vertices=ROWS).positions) == ROWS


def test_many_vertices_cost_a_fraction_of_their_text():
    """200,000 `v x y z` rows: the parse holds blocks of numbers, not a list of strings per row."""
    n = 200_000
    text = "\n".join(_vertices(n)) + "\n"
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    try:
        data = _parse(text)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert len(data.positions) == n
    # a block pending as text (~300 bytes a row) plus the numbers (7 columns, their concatenation,
    # the positions): 52 MB here; held as text to the end it was 76 MB (~380 bytes a vertex)
    assert peak < 300 * obj_parse.FLUSH_ROWS + 160 * n, f"{peak / n:.0f} bytes per vertex"
