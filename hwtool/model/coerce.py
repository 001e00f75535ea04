"""Bring component values to their one stored form, at construction (spec 6.1).

A node may be built from convenient Python values (lists, ints for floats,
enum names, numpy arrays); `coerce_node` turns each component into the form
every reader, writer and comparison relies on:

- F32 / COLOR3F / VEC3F / QUAT4F and the ``f`` columns of RECORDS are rounded
  to float32 (`f32`), F64 and ``d`` columns become Python floats;
- U8 / U16 / U32 / I32 are range-checked ints, BOOL a bool, STR a str,
  BYTES bytes;
- ENUM becomes the enum member (a member, its int value or its name), FLAGS
  a `Flags`;
- value arrays (RECORDS, F64_LIST, BYTES_LIST) become tuples, node lists
  (CHILDREN, REFS) stay lists so scripts can append;
- UCOORD accepts a `UniverseCoord` or its text (``"1 ly, 0, 0"``).

Wrong types or out-of-range values raise `ValidationError` (``HW-E-COMPONENT``)
naming the kind and component.  Assigning an attribute later is not coerced;
``node.coerce()`` does it again (writers also round F32 as they write).
"""

from __future__ import annotations

import struct
from typing import Any, Callable

from ..errors import ValidationError
from .f32 import f32
from .fields import Component, CType, fields_of
from .flags import Flags
from .geometry import CompressedGeometry
from .transform import IDENTITY, GenOri
from .ucoord import UniverseCoord

_node_class = None


def _node():
    """The Node base class (imported late: node.py imports this module)."""
    global _node_class
    if _node_class is None:
        from .node import Node
        _node_class = Node
    return _node_class

_INT_RANGES = {CType.U8: (0, 0xFF), CType.U16: (0, 0xFFFF), CType.U32: (0, 0xFFFFFFFF),
               CType.I32: (-(1 << 31), (1 << 31) - 1)}
_TUPLE_SIZES = {CType.VEC3D: 3, CType.VEC3F: 3, CType.COLOR3F: 3, CType.QUAT4F: 4}


def _fail(where: str, message: str, code: str = "HW-E-COMPONENT") -> None:
    raise ValidationError(message, code=code, where=where)


def _to_float(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) and not hasattr(v, "__float__"):
        _fail(where, f"expected a number, got {type(v).__name__}")
    return float(v)


def _int_converter(ctype: CType) -> Callable[[Any, str], int]:
    lo, hi = _INT_RANGES[ctype]

    def convert(v, where):
        if isinstance(v, bool) or not hasattr(v, "__index__"):
            _fail(where, f"expected an integer, got {type(v).__name__}")
        v = int(v)
        if not lo <= v <= hi:
            _fail(where, f"{v} is out of the {ctype.value} range {lo}..{hi}", "HW-E-COMPONENT-RANGE")
        return v
    return convert


def _tuple_converter(ctype: CType):
    n = _TUPLE_SIZES[ctype]
    single = ctype is not CType.VEC3D
    packer = struct.Struct(f">{n}{'f' if single else 'd'}")

    def convert(v, where):
        if type(v) is tuple and len(v) == n:
            try:
                return packer.unpack(packer.pack(*v))
            except (struct.error, OverflowError, TypeError):
                pass  # the general path below says what is wrong (or rounds to inf)
        values = tuple(_iterable(v, where, "numbers"))
        if len(values) != n:
            _fail(where, f"expected {n} numbers, got {len(values)}")
        out = tuple(_to_float(x, where) for x in values)
        return tuple(f32(x) for x in out) if single else out
    return convert


def _records_converter(layout: str):
    width = len(layout)
    single = tuple(c == "f" for c in layout)
    row_packer = struct.Struct(">" + layout)

    def convert(v, where):
        if hasattr(v, "tolist"):
            v = v.tolist()
        try:  # every row in C: 'd' columns become floats, 'f' columns are rounded to float32
            pack, unpack = row_packer.pack, row_packer.unpack
            return tuple(unpack(pack(*row)) for row in v)
        except (struct.error, OverflowError, TypeError):
            pass  # the general path below says which row is wrong (or rounds to inf)
        rows = []
        for i, row in enumerate(_iterable(v, where, "control points")):
            row = tuple(_iterable(row, f"{where}[{i}]", "numbers"))
            if len(row) != width:
                _fail(f"{where}[{i}]", f"a control point has {width} values ({layout}), got {len(row)}")
            rows.append(tuple(f32(_to_float(x, where)) if s else _to_float(x, where)
                              for x, s in zip(row, single)))
        return tuple(rows)
    return convert


def _enum_converter(enum):
    def convert(v, where):
        if isinstance(v, enum):
            return v
        if isinstance(v, str):
            try:
                return enum[v.upper()]
            except KeyError:
                _fail(where, f"{v!r} is not one of {', '.join(m.name.lower() for m in enum)}",
                      "HW-E-COMPONENT-ENUM")
        try:
            return enum(v)
        except (ValueError, TypeError):
            _fail(where, f"{v!r} is not a valid {enum.__name__}", "HW-E-COMPONENT-ENUM")
    return convert


def _node_list(v, where):
    Node = _node()
    if not isinstance(v, list):
        v = list(_iterable(v, where, "nodes"))
    if all(isinstance(item, Node) for item in v):
        return v
    for i, item in enumerate(v):
        if not isinstance(item, Node):
            _fail(f"{where}[{i}]", f"expected a node, got {type(item).__name__}")
    return v


def _ref(v, where):
    Node = _node()
    if v is not None and not isinstance(v, Node):
        _fail(where, f"expected a node or None, got {type(v).__name__}")
    return v


def _str(v, where):
    if not isinstance(v, str):
        _fail(where, f"expected text, got {type(v).__name__}")
    return v


def _bytes(v, where):
    if isinstance(v, bytes):
        return v
    if isinstance(v, (bytearray, memoryview)):
        return bytes(v)
    _fail(where, f"expected bytes, got {type(v).__name__}")


def _iterable(v, where, what: str):
    if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
        _fail(where, f"expected a sequence of {what}, got {type(v).__name__}")
    return v


def _bytes_list(v, where):
    return tuple(_bytes(x, f"{where}[{i}]") for i, x in enumerate(_iterable(v, where, "byte strings")))


def _f64_list(v, where):
    if hasattr(v, "tolist"):
        v = v.tolist()
    return tuple(_to_float(x, where) for x in _iterable(v, where, "numbers"))


def _bool(v, where):
    if isinstance(v, bool):
        return v
    if v in (0, 1):
        return bool(v)
    _fail(where, f"expected a bool, got {v!r}")


def _flags(v, where):
    if type(v) is Flags:
        return v
    if isinstance(v, bool) or not hasattr(v, "__index__") or not 0 <= int(v) <= 0xFFFFFFFF:
        _fail(where, f"expected annotation flags (u32), got {v!r}")
    return Flags(int(v))


def _gen_ori(v, where):
    if type(v) is GenOri:
        return v
    if v is None:
        return IDENTITY
    if not isinstance(v, GenOri):
        _fail(where, f"expected a GenOri, got {type(v).__name__}")
    return v


def _ucoord(v, where):
    if isinstance(v, UniverseCoord):
        return v
    if isinstance(v, str):
        return UniverseCoord.parse(v)
    _fail(where, f"expected a UniverseCoord, got {type(v).__name__}")


def _geometry(v, where):
    if not isinstance(v, CompressedGeometry):
        _fail(where, f"expected CompressedGeometry, got {type(v).__name__}")
    return v


def _f32(v, where):
    return f32(_to_float(v, where))


def _f64(v, where):
    return v if type(v) is float else _to_float(v, where)


def converter(comp: Component) -> Callable[[Any, str], Any]:
    """The function bringing a value of component `comp` to its stored form."""
    t = comp.ctype
    if t in _INT_RANGES:
        return _int_converter(t)
    if t in _TUPLE_SIZES:
        return _tuple_converter(t)
    if t is CType.RECORDS:
        return _records_converter(comp.layout or "")
    if t is CType.ENUM:
        return _enum_converter(comp.enum)
    simple = {CType.F32: _f32, CType.F64: _f64, CType.BOOL: _bool, CType.STR: _str,
              CType.BYTES: _bytes, CType.BYTES_LIST: _bytes_list, CType.F64_LIST: _f64_list,
              CType.FLAGS: _flags, CType.GEN_ORI: _gen_ori, CType.UCOORD: _ucoord,
              CType.REF: _ref, CType.REFS: _node_list, CType.CHILDREN: _node_list,
              CType.GEOMETRY: _geometry}
    return simple[t]


def _plan(cls) -> tuple:
    plan = cls.__dict__.get("_hw_coerce")
    if plan is None:
        plan = tuple((name, f"{cls.KIND or cls.__name__}.{name}", converter(comp))
                     for name, comp in fields_of(cls))
        setattr(cls, "_hw_coerce", plan)
    return plan


def coerce_node(node) -> None:
    """Convert every component of `node` in place to its stored form (see module doc)."""
    values = node.__dict__
    for name, where, convert in _plan(type(node)):
        value = values[name]
        new = convert(value, where)
        if new is not value:
            values[name] = new

