"""Parse `.hwt` text into a Scene (docs/hwt-format.md; spec 6.1, 14.4).

Node nesting is parsed with an explicit stack, never recursion, so a file
nested a million levels deep fails with a LimitError instead of a
RecursionError.  Every error is a `FormatError` (or `LimitError`) whose
location is ``line:column`` and whose message says what was expected.
Components may come in any order and may be left out (the model's default
is used); children follow the components or mix with them.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

from ..errors import FormatError, HwError, LimitError, at_line
from ..inputfile import read_input_bytes
from ..model.fields import CType, fields_of
from ..options import Limits
from ..binary.structure import UnknownNode, check_references, gc_paused, has_children, preorder
from .lexer import Lexer, Token, syntax_error

SUPPORTED_MAJOR = 1


@dataclasses.dataclass
class _Ref:
    label: str
    line: int
    col: int


@dataclasses.dataclass
class _Open:
    """A node whose body is being read."""

    cls: type
    tok: Token
    label: str | None
    kwargs: dict
    children: list
    refs: list  # (field, _Ref | list[_Ref] | None)
    kind_id: int = 0


def _fields(cls: type) -> dict:
    cached = cls.__dict__.get("_hwt_fields")
    if cached is None:
        cached = {name: comp for name, comp in fields_of(cls)
                  if comp.ctype is not CType.CHILDREN and name != "name"}
        setattr(cls, "_hwt_fields", cached)
    return cached


class Parser:
    def __init__(self, text: str, limits: Limits | None = None):
        self.lx = Lexer(text)
        self.limits = limits or Limits()
        self.labels: dict[str, Any] = {}
        self.fixups: list[tuple[Any, str, Any]] = []
        self.node_count = 0
        self.assembled: dict[tuple, bytes] = {}  # listings repeat (shared geometry)

    # --- token helpers ----------------------------------------------------------
    def error(self, tok: Token, expected: str) -> FormatError:
        return syntax_error(f"expected {expected}, found {tok.describe()}", tok.line, tok.col)

    def expect(self, kind: str, text: str | None = None, what: str | None = None) -> Token:
        tok = self.lx.next()
        if tok.kind != kind or (text is not None and tok.text != text):
            raise self.error(tok, what or (f"'{text}'" if text else kind))
        return tok

    def accept(self, kind: str, text: str | None = None) -> Token | None:
        tok = self.lx.peek()
        if tok.kind == kind and (text is None or tok.text == text):
            return self.lx.next()
        return None

    # --- numbers ----------------------------------------------------------------
    def integer(self, lo: int, hi: int, what: str) -> int:
        tok = self.lx.next()
        if tok.kind != "number":
            raise self.error(tok, what)
        text = tok.text
        sign = -1 if text.startswith("-") else 1
        body = text.lstrip("+-")
        try:
            value = sign * (int(body[2:], 16) if body[:2].lower() == "0x" else int(body, 10))
        except ValueError:
            raise self.error(tok, f"{what} (an integer)") from None
        if not lo <= value <= hi:
            raise syntax_error(f"{value} is out of range {lo}..{hi} for {what}", tok.line, tok.col)
        return value

    def real(self, what: str = "a number") -> float:
        tok = self.lx.next()
        if tok.kind != "number" or tok.text.lstrip("+-")[:2].lower() == "0x":
            raise self.error(tok, what)
        return float(tok.text)

    def reals(self, n: int, what: str) -> tuple[float, ...]:
        return tuple(self.real(what) for _ in range(n))

    # --- values -------------------------------------------------------------------
    def hex_bytes(self) -> bytes:
        self.expect("ident", "hex", "hex { ... }")
        self.expect("punct", "{", "'{' after hex")
        raw, line, col = self.lx.raw_block()
        digits = "".join(raw.split())
        try:
            return bytes.fromhex(digits)
        except ValueError:
            raise syntax_error("expected hex digits in pairs inside hex { ... }", line, col) from None

    def word(self, what: str) -> Token:
        tok = self.lx.next()
        if tok.kind != "ident":
            raise self.error(tok, what)
        return tok

    def enum_member(self, enum_cls: type, what: str):
        tok = self.word(what)
        try:
            return enum_cls[tok.text.upper()]
        except KeyError:
            names = ", ".join(m.name.lower() for m in enum_cls)
            raise syntax_error(f"expected {what} (one of {names}), found '{tok.text}'",
                               tok.line, tok.col) from None

    def flag_set(self, enum_cls: type, what: str) -> int:
        value = 0
        while True:
            tok = self.lx.peek()
            if tok.kind == "number":
                value |= self.integer(0, 0xFFFFFFFF, what)
            else:
                tok = self.word(what)
                if tok.text.upper() != "NONE":
                    try:
                        value |= int(enum_cls[tok.text.upper()])
                    except KeyError:
                        names = ", ".join(m.name for m in enum_cls if m)
                        raise syntax_error(f"expected {what} (names: {names}), found '{tok.text}'",
                                           tok.line, tok.col) from None
            if not self.accept("punct", "|"):
                return enum_cls(value)

    def reference(self) -> _Ref | None:
        tok = self.lx.next()
        if tok.kind == "ident" and tok.text == "none":
            return None
        if tok.kind != "label":
            raise self.error(tok, "a reference (@label or none)")
        return _Ref(tok.text[1:], tok.line, tok.col)

    def ucoord(self):
        from ..model.ucoord import UNIT_ALIASES, UNITS, UniverseCoord, parse_length
        raws = []
        for axis in range(3):
            if axis:
                self.expect("punct", ",", "',' between universe coordinate components")
            tok = self.lx.next()
            if tok.kind != "number" or tok.text.lstrip("+-")[:2].lower() == "0x" or "inf" in tok.text:
                raise self.error(tok, "a length (a decimal number and a unit, e.g. 1.5 ly)")
            nxt = self.lx.peek()  # a unit; after the last number it may be the next component
            known = nxt.kind == "ident" and (nxt.text in UNITS or nxt.text in UNIT_ALIASES)
            if nxt.kind == "ident" and not known and axis < 2:
                raise syntax_error(f"unknown length unit '{nxt.text}' (known: {', '.join(UNITS)})",
                                   nxt.line, nxt.col)
            unit = self.lx.next() if known else None
            text = f"{tok.text} {unit.text}" if unit else tok.text
            try:
                raws.append(parse_length(text))
            except HwError as exc:
                raise syntax_error(f"bad length {text!r}: {exc.message}", tok.line, tok.col) from None
        return UniverseCoord(*raws)

    def gen_ori(self):
        from ..model.transform import GenOri
        parts: dict[str, Any] = {}
        if self.accept("ident", "identity"):
            return GenOri()
        sizes = {"translation": 3, "rotation": 4, "scale": 1}
        while True:
            tok = self.lx.peek()
            n = sizes.get(tok.text) if tok.kind == "ident" else None
            if n is None:
                break
            self.lx.next()
            if tok.text in parts:
                raise syntax_error(f"{tok.text} given twice in one transform", tok.line, tok.col)
            values = self.reals(n, f"{tok.text} value")
            parts[tok.text] = values[0] if n == 1 else values
        if not parts:
            raise self.error(self.lx.peek(), "identity, or translation, rotation and/or scale")
        return GenOri(**parts)

    def bracketed(self, item, what: str) -> list:
        self.expect("punct", "[", f"'[' starting {what}")
        items = []
        while not self.accept("punct", "]"):
            if self.lx.peek().kind == "eof":
                raise self.error(self.lx.peek(), f"']' closing {what}")
            items.append(item())
        return items

    def record_row(self, layout: str):
        def row():
            self.expect("punct", "(", "'(' starting a row")
            values = self.reals(len(layout), f"one of the {len(layout)} values of a row")
            self.expect("punct", ")", f"')': a row has {len(layout)} values")
            return values
        return row

    def geometry(self):
        from ..model.geometry import BufferType, CompressedGeometry, DataPresent
        self.expect("punct", "{", "'{' starting the geometry")
        parts: dict[str, Any] = {}
        while not self.accept("punct", "}"):
            tok = self.word("a geometry field (type, present, version, data, commands) or '}'")
            if tok.text in parts or (tok.text in ("data", "commands") and "data" in parts):
                raise syntax_error(f"geometry {tok.text} given twice", tok.line, tok.col)
            if tok.text == "type":
                parts["buffer_type"] = self.enum_member(BufferType, "a buffer type")
            elif tok.text == "present":
                parts["data_present"] = self.flag_set(DataPresent, "data-present bits")
            elif tok.text == "version":
                parts["version"] = tuple(self.integer(0, 255, "a version number") for _ in range(3))
            elif tok.text == "data":
                parts["data"] = self.hex_bytes()
            elif tok.text == "commands":
                parts["data"] = self.commands()
            else:
                raise syntax_error(f"expected a geometry field (type, present, version, data, "
                                   f"commands), found '{tok.text}'", tok.line, tok.col)
        return CompressedGeometry(**parts)

    def commands(self) -> bytes:
        self.expect("punct", "{", "'{' after commands")
        lines, line, col = self.lx.raw_lines()
        try:
            from ..compress.listing import assemble
        except ImportError:
            raise syntax_error("this hwtool cannot assemble command listings; use data hex { ... }",
                               line, col) from None
        key = tuple(text for text, _ in lines)
        cached = self.assembled.get(key)
        if cached is not None:
            return cached
        try:
            data = self.assembled[key] = bytes(assemble(list(key)))
            return data
        except HwError as exc:
            # The listing counts its own lines from 1; say where that is in this file.
            m = re.fullmatch(r"(\d+):(\d+)", exc.where or "")
            if m and 1 <= int(m.group(1)) <= len(lines):
                line, col = lines[int(m.group(1)) - 1][1], int(m.group(2))
            raise syntax_error(f"bad command listing: {exc.message}", line, col) from None

    def value(self, comp, what: str):
        ct = comp.ctype
        if ct in (CType.U8, CType.U16, CType.U32, CType.I32):
            lo, hi = {CType.U8: (0, 0xFF), CType.U16: (0, 0xFFFF), CType.U32: (0, 0xFFFFFFFF),
                      CType.I32: (-(1 << 31), (1 << 31) - 1)}[ct]
            return self.integer(lo, hi, f"an integer for {what}")
        if ct in (CType.F32, CType.F64):
            return self.real(f"a number for {what}")
        if ct is CType.BOOL:
            tok = self.word(f"true or false for {what}")
            if tok.text not in ("true", "false"):
                raise self.error(tok, f"true or false for {what}")
            return tok.text == "true"
        if ct is CType.STR:
            parts = [self.expect("string", what=f"a string for {what}").text]
            while self.lx.peek().kind == "string":  # adjacent literals join (multi-line text)
                parts.append(self.lx.next().text)
            return "".join(parts)
        if ct is CType.BYTES:
            return self.hex_bytes()
        if ct in (CType.VEC3D, CType.VEC3F, CType.COLOR3F):
            return self.reals(3, f"3 numbers for {what}")
        if ct is CType.QUAT4F:
            return self.reals(4, f"4 numbers for {what}")
        if ct is CType.GEN_ORI:
            return self.gen_ori()
        if ct is CType.UCOORD:
            return self.ucoord()
        if ct is CType.ENUM:
            return self.enum_member(comp.enum, f"a value for {what}")
        if ct is CType.FLAGS:
            return self.flag_set(comp.enum, f"flags for {what}")
        if ct is CType.REF:
            return self.reference()
        if ct is CType.REFS:
            refs = self.bracketed(self.reference, f"the references of {what}")
            if any(r is None for r in refs):
                raise self.error(self.lx.peek(), f"only @labels in {what}")
            return refs
        if ct is CType.RECORDS:
            return tuple(self.bracketed(self.record_row(comp.layout or ""), f"the rows of {what}"))
        if ct is CType.F64_LIST:
            return tuple(self.bracketed(lambda: self.real(f"a number in {what}"), what))
        if ct is CType.BYTES_LIST:
            return tuple(self.bracketed(self.hex_bytes, what))
        if ct is CType.GEOMETRY:
            return self.geometry()
        raise syntax_error(f"component type {ct.value} has no text form", 0, 0)

    # --- nodes ------------------------------------------------------------------------
    def node_header(self, tok: Token) -> _Open:
        from ..model.node import KINDS_BY_ID, KINDS_BY_NAME
        self.node_count += 1
        if self.node_count > self.limits.max_nodes:
            raise LimitError(f"more than {self.limits.max_nodes} nodes", code="HW-E-LIMIT-NODES",
                             where=at_line(tok.line, tok.col))
        if tok.text == "unknown":
            label = self.accept("label")
            kind_id = self.integer(0, 0xFFFF, "the record kind id of an unknown node")
            if kind_id in KINDS_BY_ID:
                raise syntax_error(f"kind id {kind_id} is a known kind; write it by name",
                                   tok.line, tok.col)
            self.expect("punct", "{", "'{' starting the unknown node")
            return _Open(UnknownNode, tok, label.text[1:] if label else None, {}, [], [], kind_id)
        cls = KINDS_BY_NAME.get(tok.text)
        if cls is None:
            raise syntax_error(f"unknown node kind '{tok.text}' (kinds: "
                               f"{', '.join(sorted(KINDS_BY_NAME))}, unknown)", tok.line, tok.col)
        label = self.accept("label")
        name = self.accept("string")
        self.expect("punct", "{", f"'{{' starting the {tok.text}")
        kwargs = {"name": name.text} if name else {}
        return _Open(cls, tok, label.text[1:] if label else None, kwargs, [], [])

    def component(self, frame: _Open, tok: Token) -> None:
        if frame.cls is UnknownNode:
            if tok.text != "payload":
                raise syntax_error(f"expected payload or a child node, found '{tok.text}'",
                                   tok.line, tok.col)
            if "payload" in frame.kwargs:
                raise syntax_error("payload given twice", tok.line, tok.col)
            frame.kwargs["payload"] = self.hex_bytes()
            return
        comp = _fields(frame.cls)[tok.text]
        if tok.text in frame.kwargs or any(f == tok.text for f, _ in frame.refs):
            raise syntax_error(f"{tok.text} given twice", tok.line, tok.col)
        value = self.value(comp, f"{frame.cls.KIND}.{tok.text}")
        if comp.ctype in (CType.REF, CType.REFS):
            frame.refs.append((tok.text, value))  # resolved once every label is known
        else:
            frame.kwargs[tok.text] = value

    def finish(self, frame: _Open) -> Any:
        tok = frame.tok
        try:
            if frame.cls is UnknownNode:
                node = UnknownNode(kind_id=frame.kind_id, payload=frame.kwargs.get("payload", b""),
                                   children=frame.children)
            else:
                kwargs = frame.kwargs
                if has_children(frame.cls):
                    kwargs["children"] = frame.children
                node = frame.cls(**kwargs)
        except HwError as exc:
            raise FormatError(f"{tok.text}: {exc.message}", code=exc.code,
                              where=at_line(tok.line, tok.col)) from None
        except (TypeError, ValueError) as exc:
            raise FormatError(f"{tok.text}: {exc}", code="HW-E-HWT-VALUE",
                              where=at_line(tok.line, tok.col)) from None
        if frame.label is not None:
            if frame.label in self.labels:
                raise syntax_error(f"label @{frame.label} is defined twice", tok.line, tok.col)
            self.labels[frame.label] = node
        for fname, ref in frame.refs:
            self.fixups.append((node, fname, ref))
        return node

    def parse(self):
        from ..model.scene import Scene
        head = self.lx.next()
        if head.kind != "ident" or head.text != "hwt":
            raise self.error(head, "the header 'hwt 1.0'")
        version = self.lx.next()
        if version.kind != "number" or not re.fullmatch(r"\d+(\.\d+)?", version.text):
            raise self.error(version, "a version number like 1.0 after 'hwt'")
        if int(version.text.split(".")[0]) != SUPPORTED_MAJOR:
            raise syntax_error(f".hwt version {version.text}; this hwtool reads {SUPPORTED_MAJOR}.x",
                               version.line, version.col)
        roots: list = []
        stack: list[_Open] = []
        max_depth = self.limits.max_depth
        while True:
            tok = self.lx.next()
            if tok.kind == "eof":
                if stack:
                    open_tok = stack[-1].tok
                    raise syntax_error(f"end of file inside {open_tok.text} opened at "
                                       f"{open_tok.line}:{open_tok.col}: expected '}}'",
                                       tok.line, tok.col)
                break
            if tok.kind == "punct" and tok.text == "}" and stack:
                node = self.finish(stack.pop())
                (stack[-1].children if stack else roots).append(node)
                continue
            if tok.kind != "ident":
                raise self.error(tok, "a component name or a node" if stack else "a node kind")
            frame = stack[-1] if stack else None
            if frame is not None and (tok.text in _fields(frame.cls) if frame.cls is not UnknownNode
                                      else tok.text == "payload"):
                self.component(frame, tok)
                continue
            if frame is not None and tok.text == "name":
                raise syntax_error(f"expected a component of {frame.tok.text}, found 'name' (a name "
                                   f"goes in the node header: {frame.tok.text} \"...\" {{)",
                                   tok.line, tok.col)
            if frame is not None and not has_children(frame.cls):
                raise syntax_error(f"expected a component of {frame.tok.text} "
                                   f"({', '.join(_fields(frame.cls))}) or '}}', found '{tok.text}'",
                                   tok.line, tok.col)
            if len(stack) >= max_depth + 1:
                raise LimitError(f"nesting deeper than {max_depth} levels", code="HW-E-LIMIT-DEPTH",
                                 where=at_line(tok.line, tok.col))
            stack.append(self.node_header(tok))
        self.resolve()
        scene = Scene(roots=roots)
        check_references(preorder(scene))
        return scene

    def resolve(self) -> None:
        for node, fname, ref in self.fixups:
            if ref is None:
                continue  # `none`: the default already
            if isinstance(ref, list):
                setattr(node, fname, [self.target(r) for r in ref])
            else:
                setattr(node, fname, self.target(ref))

    def target(self, ref: _Ref):
        node = self.labels.get(ref.label)
        if node is None:
            raise FormatError(f"reference to undefined label @{ref.label}", code="HW-E-HWT-LABEL",
                              where=at_line(ref.line, ref.col))
        return node


def from_text(text: str, limits: Limits | None = None):
    """Parse `.hwt` text into a Scene (a leading byte-order mark is ignored)."""
    if text.startswith("\ufeff"):
        text = text[1:]
    with gc_paused():
        return Parser(text, limits).parse()


def read_file(path: Path, options=None, diag=None):
    """Registry reader (hwtool.formats)."""
    limits = getattr(options, "limits", None)
    raw = read_input_bytes(path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise FormatError("not UTF-8 text", code="HW-E-HWT-UTF8", where=at_line(line, col),
                          file=str(path)) from None
    try:
        return from_text(text, limits)
    except HwError as exc:
        raise exc.with_file(str(path))
