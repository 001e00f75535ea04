"""Hypothesis strategies for scenes of every object kind, built from `fields_of` alone.

Values come from each component's CType, so a kind added to the model is
generated (and round-trip tested) without touching this file.  References
point only at nodes that cannot make an instancing cycle; unknown records
(kind ids no kind uses) appear among the nodes too.
"""

from __future__ import annotations

from hypothesis import strategies as st

from hwtool.binary.structure import UnknownNode, has_children
from hwtool.model import (ALL_KINDS, KINDS_BY_ID, BufferType, CompressedGeometry, CType, DataPresent,
                          Flags, GenOri, Prototype, Scene, UniverseCoord, fields_of)

F64 = st.floats(allow_nan=False)
F32 = st.floats(width=32, allow_nan=False)
INTS = {CType.U8: (0, 0xFF), CType.U16: (0, 0xFFFF), CType.U32: (0, 0xFFFFFFFF),
        CType.I32: (-(1 << 31), (1 << 31) - 1)}
RAW = st.integers(-(1 << 255), (1 << 255) - 1) | st.integers(-(1 << 200), 1 << 200).map(lambda v: v << 20)
# names that become .hwt labels, collide, look generated, or are any text
NAMES = st.sampled_from(["", "door", "door", "n1", "_x9", "two words"]) | st.text(max_size=8)
UNKNOWN_IDS = st.integers(0, 0xFFFF).filter(lambda k: k not in KINDS_BY_ID)


def _records(layout: str):
    return st.lists(st.tuples(*(F32 if c == "f" else F64 for c in layout)), max_size=4).map(tuple)


def value_strategy(comp):
    t = comp.ctype
    if t in INTS:
        return st.integers(*INTS[t])
    simple = {
        CType.F32: F32, CType.F64: F64, CType.BOOL: st.booleans(),
        CType.STR: st.text(max_size=12), CType.BYTES: st.binary(max_size=24),
        CType.VEC3D: st.tuples(F64, F64, F64), CType.VEC3F: st.tuples(F32, F32, F32),
        CType.COLOR3F: st.tuples(F32, F32, F32), CType.QUAT4F: st.tuples(F32, F32, F32, F32),
        CType.GEN_ORI: st.builds(GenOri, st.tuples(F64, F64, F64), st.tuples(F32, F32, F32, F32), F64),
        CType.UCOORD: st.builds(UniverseCoord, RAW, RAW, RAW),
        CType.FLAGS: st.integers(0, 0xFFFFFFFF).map(Flags) | st.sampled_from(list(Flags)),
        CType.F64_LIST: st.lists(F64, max_size=4).map(tuple),
        CType.BYTES_LIST: st.lists(st.binary(max_size=8), max_size=3).map(tuple),
        CType.GEOMETRY: st.builds(
            CompressedGeometry, st.sampled_from(list(BufferType)),
            st.integers(0, 255).map(DataPresent), st.binary(max_size=40),
            st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))),
    }
    if t in simple:
        return simple[t]
    if t is CType.ENUM:
        return st.sampled_from(list(comp.enum))
    if t is CType.RECORDS:
        return _records(comp.layout)
    raise AssertionError(f"no strategy for {t}")


@st.composite
def node_of(draw, cls):
    if cls is UnknownNode:
        return UnknownNode(kind_id=draw(UNKNOWN_IDS), payload=draw(st.binary(max_size=16)))
    kwargs = {"name": draw(NAMES)}
    for name, comp in fields_of(cls):
        if comp.ctype in (CType.REF, CType.REFS, CType.CHILDREN) or name == "name":
            continue
        kwargs[name] = draw(value_strategy(comp))
    return cls(**kwargs)


KINDS = st.sampled_from(list(ALL_KINDS) + [UnknownNode])


@st.composite
def scenes(draw, max_nodes: int = 10, kinds=KINDS):
    """A scene of up to `max_nodes` nodes of any kinds, with references set."""
    count = draw(st.integers(1, max_nodes))
    nodes = [draw(node_of(draw(kinds))) for _ in range(count)]
    roots: list = []
    groups: list = []   # nodes that can take children, in creation order
    parent_of: dict = {}
    for node in nodes:
        if groups and draw(st.booleans()):
            parent = draw(st.sampled_from(groups))
            parent.children.append(node)
            parent_of[id(node)] = parent
        else:
            roots.append(node)
        if has_children(type(node)):
            groups.append(node)

    def inside_prototype(node) -> bool:
        p = parent_of.get(id(node))
        while p is not None:
            if isinstance(p, Prototype):
                return True
            p = parent_of.get(id(p))
        return False

    for node in nodes:
        if isinstance(node, UnknownNode):
            continue
        # a node inside a prototype never refers to a prototype: no instancing cycle
        targets = [n for n in nodes if not (isinstance(n, Prototype) and inside_prototype(node))]
        for name, comp in fields_of(type(node)):
            if comp.ctype is CType.REF:
                setattr(node, name, draw(st.none() | st.sampled_from(targets)))
            elif comp.ctype is CType.REFS:
                setattr(node, name, draw(st.lists(st.sampled_from(targets), max_size=3)))
    return Scene(roots=roots)

