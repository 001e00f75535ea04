"""Stored forms are fixed points: building a node from a node's own values changes nothing.

Readers construct nodes from decoded values and writers encode stored values, so
construction must be idempotent for the round-trip law (and the same value must
always give the same stored form).
"""

from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st

import hwtool.model as M
from hwtool.model import CType, fields_of
from hwtool.model.coerce import converter

floats = st.floats(allow_nan=False, width=64)
small = st.floats(-1e6, 1e6, allow_nan=False)


def value_for(comp, draw):
    t = comp.ctype
    if t in (CType.F32, CType.F64):
        return draw(floats)
    if t is CType.U8:
        return draw(st.integers(0, 255))
    if t is CType.BOOL:
        return draw(st.booleans())
    if t is CType.STR:
        return draw(st.text(max_size=8))
    if t is CType.BYTES:
        return draw(st.binary(max_size=8))
    if t in (CType.COLOR3F, CType.VEC3F, CType.VEC3D):
        return tuple(draw(floats) for _ in range(3))
    if t is CType.ENUM:
        return draw(st.sampled_from(list(comp.enum)))
    if t is CType.FLAGS:
        return draw(st.integers(0, 0xFFFF))
    if t is CType.RECORDS:
        return [tuple(draw(small) for _ in comp.layout) for _ in range(draw(st.integers(0, 4)))]
    if t is CType.F64_LIST:
        return [draw(small) for _ in range(draw(st.integers(0, 4)))]
    if t is CType.BYTES_LIST:
        return [draw(st.binary(max_size=4)) for _ in range(draw(st.integers(0, 3)))]
    if t is CType.GEN_ORI:
        return M.GenOri(tuple(draw(small) for _ in range(3)), tuple(draw(small) for _ in range(4)), draw(small))
    if t is CType.UCOORD:
        return M.UniverseCoord(*(draw(st.integers(-(1 << 255), (1 << 255) - 1)) for _ in range(3)))
    return None  # children, references, geometry: left at their defaults


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b and type(a) is type(b)


@settings(max_examples=400)
@given(st.sampled_from(M.ALL_KINDS), st.data())
def test_construction_is_idempotent(kind, data):
    values = {}
    for name, comp in fields_of(kind):
        v = value_for(comp, data.draw)
        if v is not None:
            values[name] = v
    node = kind(**values)
    again = kind(**{name: getattr(node, name) for name in values})
    for name, comp in fields_of(kind):
        if name not in values:
            continue
        stored = getattr(node, name)
        assert same(getattr(again, name), stored), name
        assert same(converter(comp)(stored, name), stored), name
