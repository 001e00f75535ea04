"""Write a Scene as canonical `.hwt` text (docs/hwt-format.md; spec 6.1, 14.4).

The text holds exactly what `.hwb` holds and nothing derived: byte and row
counts appear only as comments.  Every component is written (except empty
flags and names), in declaration order, one per line, so the output is
canonical: the same Scene always gives the same text, and parsing it and
writing again gives it back unchanged.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Callable

from ..errors import HwError, InternalError, ValidationError, at_node
from ..model.fields import CType, fields_of
from ..binary.structure import (UnknownNode, check_references, check_unknown, gc_paused, has_children,
                                iter_refs, preorder)
from . import values as V

FORMAT_VERSION = "1.0"
INDENT = "  "
_LABEL_OK = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_GENERATED = re.compile(r"n\d+\Z")


class _Ctx:
    def __init__(self, labels: dict[int, str], listings: bool = True):
        self.labels = labels
        self.use_listings = listings
        self.listings: dict[tuple, list[str] | None] = {}  # streams repeat (shared geometry)

    def ref(self, target: Any) -> str:
        return "none" if target is None else "@" + self.labels[id(target)]


Formatter = Callable[[Any, str, _Ctx], str]


def _hex_block(data: bytes, indent: str) -> str:
    if not data:
        return "hex {}"
    inner = indent + INDENT
    body = "\n".join(inner + line for line in V.hex_lines(bytes(data)))
    return f"hex {{  # {_count(len(data), 'byte')}\n{body}\n{indent}}}"


def _string(text: str, indent: str, ctx) -> str:
    """One literal; text of several lines as one literal per line (adjacent literals join),
    so Java source diffs line by line."""
    if not isinstance(text, str):
        raise TypeError(f"expected text, got {type(text).__name__}")
    pieces = text.split("\n")
    if len(pieces) < 3 and not (len(pieces) == 2 and pieces[1]):
        return V.quote(text)  # one line, possibly ending in a newline
    lines = [p + "\n" for p in pieces[:-1]] + ([pieces[-1]] if pieces[-1] else [])
    inner = indent + INDENT
    return "\n".join([V.quote(lines[0])] + [inner + V.quote(line) for line in lines[1:]])


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _floats(fmt: Callable[[float], str]) -> Formatter:
    return lambda v, indent, ctx: " ".join(fmt(x) for x in v)


_IDENTITY = "translation 0.0 0.0 0.0 rotation 0.0 0.0 0.0 1.0 scale 1.0"


def _gen_ori(v, indent, ctx) -> str:
    t = " ".join(V.format_f64(x) for x in v.translation)
    r = " ".join(V.format_f32(x) for x in v.rotation)
    text = f"translation {t} rotation {r} scale {V.format_f64(v.scale)}"
    return "identity" if text == _IDENTITY else text


def _records(layout: str) -> Formatter:
    fmts = [V.format_f32 if c == "f" else V.format_f64 for c in layout]

    def fmt(rows, indent, ctx):
        if not rows:
            return "[]"
        inner = indent + INDENT
        lines = [f"{inner}({' '.join(f(x) for f, x in zip(fmts, row))})" for row in rows]
        return f"[  # {_count(len(rows), 'row')}\n" + "\n".join(lines) + f"\n{indent}]"
    return fmt


def _bytes_list(items, indent, ctx) -> str:
    if not items:
        return "[]"
    inner = indent + INDENT
    return "[\n" + "\n".join(inner + _hex_block(i, inner) for i in items) + f"\n{indent}]"


def _geometry(cg, indent, ctx) -> str:
    from ..model.geometry import DataPresent
    inner = indent + INDENT
    lines = [
        "{",
        f"{inner}type {V.enum_name(cg.buffer_type)}",
        f"{inner}present {V.flags_text(cg.data_present, DataPresent, lower=True)}",
        f"{inner}version {' '.join(str(int(x)) for x in cg.version)}",
    ]
    key = (bytes(cg.data), int(cg.buffer_type), int(cg.data_present), tuple(cg.version))
    listing = ctx.listings.get(key, False) if ctx.use_listings else None
    if listing is False:
        listing = ctx.listings[key] = _listing(cg)
    if listing is None:
        lines.append(f"{inner}data {_hex_block(bytes(cg.data), inner)}")
    else:
        lines.append(f"{inner}commands {{  # {_count(len(cg.data), 'byte')}")
        lines.extend(inner + INDENT + line for line in listing)
        lines.append(f"{inner}}}")
    lines.append(f"{indent}}}")
    return "\n".join(lines)


def _listing(cg) -> list[str] | None:
    """The decoder area's command listing when it reassembles to the same bits, else None."""
    if not cg.data:
        return None
    try:
        from ..compress import listing
    except ImportError:
        return None
    try:
        lines = listing.disassemble(cg)
        if listing.assemble(lines) != bytes(cg.data):
            return None
    except Exception:  # noqa: BLE001 - any stream the listing cannot express stays hex, exactly
        return None
    if any(line.strip() == "}" or "\n" in line for line in lines):
        return None
    return [line.rstrip() for line in lines]


def _formatter(ctype: CType, comp) -> Formatter:
    simple: dict[CType, Formatter] = {
        CType.U8: lambda v, i, c: str(int(v)),
        CType.U16: lambda v, i, c: str(int(v)),
        CType.U32: lambda v, i, c: str(int(v)),
        CType.I32: lambda v, i, c: str(int(v)),
        CType.F32: lambda v, i, c: V.format_f32(v),
        CType.F64: lambda v, i, c: V.format_f64(v),
        CType.BOOL: lambda v, i, c: "true" if v else "false",
        CType.STR: _string,
        CType.BYTES: lambda v, i, c: _hex_block(v, i),
        CType.VEC3D: _floats(V.format_f64),
        CType.VEC3F: _floats(V.format_f32),
        CType.COLOR3F: _floats(V.format_f32),
        CType.QUAT4F: _floats(V.format_f32),
        CType.GEN_ORI: _gen_ori,
        CType.UCOORD: lambda v, i, c: V.ucoord_text(v),
        CType.ENUM: lambda v, i, c: V.enum_name(comp.enum(v)),
        CType.FLAGS: lambda v, i, c: V.flags_text(v, comp.enum),
        CType.REF: lambda v, i, c: c.ref(v),
        CType.REFS: lambda v, i, c: "[" + " ".join(c.ref(t) for t in v) + "]",
        CType.F64_LIST: lambda v, i, c: "[" + " ".join(V.format_f64(x) for x in v) + "]",
        CType.BYTES_LIST: _bytes_list,
        CType.GEOMETRY: _geometry,
    }
    if ctype is CType.RECORDS:
        return _records(comp.layout or "")
    if ctype not in simple:
        raise InternalError(f"no .hwt form for component type {ctype.value}")
    return simple[ctype]


_PLANS: dict[type, tuple] = {}


def _plan(cls: type) -> tuple:
    """(name, formatter, omitted when empty) per component of a kind, computed once."""
    plan = _PLANS.get(cls)
    if plan is None:
        plan = tuple((name, _formatter(comp.ctype, comp), name == "flags")
                     for name, comp in fields_of(cls)
                     if comp.ctype is not CType.CHILDREN and name != "name")
        _PLANS[cls] = plan
    return plan


def assign_labels(order: list, referenced: set[int]) -> dict[int, str]:
    """Labels of referenced nodes: the name when it is an identifier no other referenced
    node claims (and not of the generated form ``n<digits>``), else ``n<pre-order index>``."""
    claims: dict[str, int] = {}
    for node, _ in order:
        if id(node) in referenced:
            name = getattr(node, "name", "")
            if _LABEL_OK.match(name) and not _GENERATED.match(name):
                claims[name] = claims.get(name, 0) + 1
    labels = {}
    for i, (node, _) in enumerate(order):
        if id(node) in referenced:
            name = getattr(node, "name", "")
            labels[id(node)] = name if claims.get(name) == 1 else f"n{i}"
    return labels


def to_text(scene, *, listings: bool = True) -> str:
    """The canonical `.hwt` text of a scene.

    ``listings=False`` writes every geometry stream as hex instead of its command
    listing (ttx's ``-i``): not canonical, but it reads back to the same bytes.
    """
    with gc_paused():
        return _write(scene, listings)


def _write(scene, listings: bool) -> str:
    from ..binary.writer import to_bytes
    from ..model.node import KINDS_BY_NAME
    # The text holds exactly what .hwb holds: what .hwb cannot encode (a value assigned
    # after construction out of its range, NaN, a wrong type) is refused here too.
    to_bytes(scene)
    order = preorder(scene)
    check_references(order)
    referenced = {id(t) for node, _ in order for _, t in iter_refs(node) if t is not None}
    ctx = _Ctx(assign_labels(order, referenced), listings)
    out = [f"hwt {FORMAT_VERSION}"]
    open_depths: list[int] = []
    for i, (node, depth) in enumerate(order):
        while open_depths and open_depths[-1] >= depth:
            out.append(INDENT * open_depths.pop() + "}")
        indent = INDENT * depth
        inner = indent + INDENT
        label = f" @{ctx.labels[id(node)]}" if id(node) in ctx.labels else ""
        cls = type(node)
        if cls is UnknownNode:
            check_unknown(node, str(i))
            out.append(f"{indent}unknown{label} {int(node.kind_id)} {{")
            out.append(f"{inner}payload {_hex_block(bytes(node.payload), inner)}")
        else:
            if KINDS_BY_NAME.get(cls.KIND) is not cls:
                raise ValidationError(f"{cls.__name__} is not a registered node kind",
                                      code="HW-E-HWT-KIND", where=at_node(str(i)))
            name = f" {V.quote(node.name)}" if node.name else ""
            out.append(f"{indent}{cls.KIND}{label}{name} {{")
            for fname, fmt, skip_zero in _plan(cls):
                value = getattr(node, fname)
                if skip_zero and not value:
                    continue
                try:
                    text = fmt(value, inner, ctx)
                except HwError as exc:
                    raise ValidationError(f"{cls.KIND}.{fname}: {exc.message}", code=exc.code,
                                          where=at_node(str(i))) from None
                except (TypeError, ValueError, AttributeError, KeyError, OverflowError) as exc:
                    raise ValidationError(f"{cls.KIND}.{fname} = {value!r} cannot be written: {exc}",
                                          code="HW-E-HWT-VALUE", where=at_node(str(i))) from None
                out.append(f"{inner}{fname} {text}")
        if has_children(cls) and node.children:
            open_depths.append(depth)
        else:
            out.append(indent + "}")
    while open_depths:
        out.append(INDENT * open_depths.pop() + "}")
    return "\n".join(out) + "\n"


def write_file(scene, path: Path, options=None, diag=None) -> dict:
    """Registry writer (hwtool.formats): write atomically, ``-`` = stdout."""
    from ..atomic import write_text
    text = to_text(scene)
    try:
        write_text(path, text)
    except HwError as exc:
        raise exc.with_file(str(path))
    return {"bytes": len(text.encode("utf-8"))}
