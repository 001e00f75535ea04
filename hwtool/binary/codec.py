"""Per-kind record codecs, compiled once from the kind's component declarations.

The `.hwb` payload of a node is its components in declaration order
(`fields_of`, which is the spec table's order), each encoded by its `CType`
(docs/hwb-format.md, "Components").  Rather than dispatch on the type of every
field of every node, each kind gets a generated pair of functions: runs of
fixed-size components become one `struct.Struct` call, variable-size ones call
a small helper.  Adding a node kind to the model therefore needs no code here.

Encode functions return the payload bytes; decode functions read a payload at
``buf[pos:end]`` and return the node, registering references for the reader
to resolve once every node exists.  Decoded values are built directly in the
stored form of `hwtool.model.coerce` (float32-exact floats, enum members,
tuples for value arrays, lists for node lists), so nodes are made without
re-running that coercion.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import struct
from enum import Enum
from typing import Any, Callable

from ..errors import FormatError, InternalError, LimitError, at_byte
from ..model.fields import CType, fields_of
from . import layout

# CType -> struct codes of the fixed-size kinds (one code per stored value).
_FIXED = {
    CType.U8: "B", CType.U16: "H", CType.U32: "I", CType.I32: "i",
    CType.F32: "f", CType.F64: "d", CType.BOOL: "B",
    CType.VEC3D: "ddd", CType.VEC3F: "fff", CType.COLOR3F: "fff", CType.QUAT4F: "ffff",
    CType.GEN_ORI: "dddffffd", CType.ENUM: "B", CType.FLAGS: "I", CType.REF: "I",
}
_TUPLES = {CType.VEC3D, CType.VEC3F, CType.COLOR3F, CType.QUAT4F}
_RECORD_CODES = set("df")  # RECORDS columns: f64 or f32 (model.coerce makes floats of both)


@dataclasses.dataclass
class DecodeContext:
    """What decoders share while reading one file."""

    node_count: int
    max_string_bytes: int
    refs: list = dataclasses.field(default_factory=list)      # (node, field, index)
    ref_lists: list = dataclasses.field(default_factory=list)  # (node, field, [index])


class KindCodec:
    """The generated encode and decode functions of one node class.  Each is compiled when first
    used: a conversion only writes, `inspect` only reads, and compiling both sides of all 32
    kinds took 11 ms (decode 7)."""

    def __init__(self, cls: type, encode_source: str, decode_source: str, env: dict):
        self.cls = cls
        self.source = encode_source + "\n" + decode_source  # the generated code, for debugging
        self._sources = {"encode": encode_source, "decode": decode_source}
        self._env = env

    def _function(self, name: str):
        code = compile(self._sources[name], f"<hwb codec {self.cls.__name__}>", "exec")
        exec(code, self._env)  # noqa: S102 - our own generated source, no input in it
        return self._env[name]

    @functools.cached_property
    def encode(self) -> Callable[[Any, dict], bytes]:
        return self._function("encode")

    @functools.cached_property
    def decode(self) -> Callable[[bytes, int, int, DecodeContext], Any]:
        return self._function("decode")


_CODECS: dict[type, KindCodec] = {}


def codec_for(cls: type) -> KindCodec:
    codec = _CODECS.get(cls)
    if codec is None:
        codec = _CODECS[cls] = _compile(cls)
    return codec


# --- helpers the generated code calls ------------------------------------------------------

def _short(pos: int, need: int, end: int, what: str) -> FormatError:
    return FormatError(f"record too short: {what} needs {need} bytes, {max(end - pos, 0)} left",
                       code="HW-E-HWB-SHORT", where=at_byte(pos))


def _nan(pos: int, what: str) -> FormatError:
    return FormatError(f"{what} is NaN (not a valid component value)", code="HW-E-HWB-NAN",
                       where=at_byte(pos))


def _enc_str(value: str) -> bytes:
    data = value.encode("utf-8")
    return layout.U32.pack(len(data)) + data


def _dec_str(buf: bytes, pos: int, end: int, ctx: DecodeContext, what: str) -> tuple[str, int]:
    raw, pos2 = _dec_bytes(buf, pos, end, ctx, what)
    try:
        return raw.decode("utf-8"), pos2
    except UnicodeDecodeError as exc:
        raise FormatError(f"{what} is not valid UTF-8 ({exc.reason})", code="HW-E-HWB-UTF8",
                          where=at_byte(pos + 4 + exc.start)) from None


def _enc_bytes(value: bytes) -> bytes:
    if not isinstance(value, (bytes, bytearray, memoryview)):
        raise TypeError(f"expected bytes, got {type(value).__name__}")
    return layout.U32.pack(len(value)) + bytes(value)


def _dec_count(buf: bytes, pos: int, end: int, item: int, what: str) -> int:
    """Read a u32 count and check `count * item` bytes remain before anything is allocated."""
    if pos + 4 > end:
        raise _short(pos, 4, end, f"{what} count")
    n = layout.U32.unpack_from(buf, pos)[0]
    if n * item > end - pos - 4:
        raise FormatError(f"{what}: count {n} exceeds the {end - pos - 4} bytes left in the record",
                          code="HW-E-HWB-COUNT", where=at_byte(pos))
    return n


def _dec_bytes(buf: bytes, pos: int, end: int, ctx: DecodeContext, what: str) -> tuple[bytes, int]:
    n = _dec_count(buf, pos, end, 1, what)
    if n > ctx.max_string_bytes:
        raise LimitError(f"{what} of {n} bytes exceeds the cap of {ctx.max_string_bytes}",
                         code="HW-E-LIMIT-STRING", where=at_byte(pos))
    pos += 4
    return buf[pos:pos + n], pos + n


def _enc_ref(target: Any, index: dict) -> int:
    return layout.NO_REF if target is None else index[id(target)]


def _dec_ref(value: int, pos: int, ctx: DecodeContext, what: str) -> int:
    if value != layout.NO_REF and value >= ctx.node_count:
        raise FormatError(f"{what} refers to node {value}, but the file has {ctx.node_count}",
                          code="HW-E-HWB-REF", where=at_byte(pos))
    return value


def _enc_refs(targets: Any, index: dict) -> bytes:
    ids = [index[id(t)] for t in targets]
    return struct.pack(f">I{len(ids)}I", len(ids), *ids)


def _dec_refs(buf: bytes, pos: int, end: int, ctx: DecodeContext, what: str) -> tuple[list, int]:
    n = _dec_count(buf, pos, end, 4, what)
    values = list(struct.unpack_from(f">{n}I", buf, pos + 4))
    for k, v in enumerate(values):
        if v >= ctx.node_count:  # NO_REF included: a list holds nodes only
            raise FormatError(f"{what} refers to node {v}, but the file has {ctx.node_count}",
                              code="HW-E-HWB-REF", where=at_byte(pos + 4 + 4 * k))
    return values, pos + 4 + 4 * n


def _enc_f64_list(values: Any) -> bytes:
    values = tuple(values)
    if any(v != v for v in values):
        raise ValueError("NaN is not a valid component value")
    return struct.pack(f">I{len(values)}d", len(values), *values)


def _dec_f64_list(buf: bytes, pos: int, end: int, what: str) -> tuple[tuple, int]:
    n = _dec_count(buf, pos, end, 8, what)
    values = struct.unpack_from(f">{n}d", buf, pos + 4)
    if any(v != v for v in values):
        raise _nan(pos + 4, what)
    return values, pos + 4 + 8 * n


def _enc_bytes_list(items: Any) -> bytes:
    items = list(items)
    return layout.U32.pack(len(items)) + b"".join(_enc_bytes(i) for i in items)


def _dec_bytes_list(buf: bytes, pos: int, end: int, ctx: DecodeContext, what: str) -> tuple[tuple, int]:
    n = _dec_count(buf, pos, end, 4, what)
    pos += 4
    items = []
    for _ in range(n):
        item, pos = _dec_bytes(buf, pos, end, ctx, what)
        items.append(item)
    return tuple(items), pos


def _record_struct(layout_codes: str) -> struct.Struct:
    if not layout_codes or set(layout_codes) - _RECORD_CODES:
        raise InternalError(f"bad RECORDS layout {layout_codes!r}")
    return struct.Struct(">" + layout_codes)


def _enc_records(rows: Any, row: struct.Struct) -> bytes:
    rows = tuple(rows)
    out = [layout.U32.pack(len(rows))]
    for r in rows:
        if any(v != v for v in r):
            raise ValueError("NaN is not a valid component value")
        out.append(row.pack(*r))
    return b"".join(out)


def _dec_records(buf: bytes, pos: int, end: int, row: struct.Struct, what: str) -> tuple[tuple, int]:
    n = _dec_count(buf, pos, end, row.size, what)
    start = pos + 4
    stop = start + n * row.size
    rows = tuple(row.iter_unpack(buf[start:stop]))
    for k, r in enumerate(rows):
        if any(v != v for v in r):
            raise _nan(start + k * row.size, what)
    return rows, stop


def _enc_ucoord(coord: Any) -> bytes:
    n = layout.UCOORD_AXIS_BYTES
    return b"".join(v.to_bytes(n, "big", signed=True) for v in (coord.x, coord.y, coord.z))


def _dec_ucoord(buf: bytes, pos: int, end: int, what: str) -> tuple[Any, int]:
    from ..model.ucoord import UniverseCoord
    n = layout.UCOORD_AXIS_BYTES
    if pos + 3 * n > end:
        raise _short(pos, 3 * n, end, what)
    xyz = [int.from_bytes(buf[pos + k * n:pos + (k + 1) * n], "big", signed=True) for k in range(3)]
    return UniverseCoord(*xyz), pos + 3 * n


def _enc_geometry(cg: Any) -> bytes:
    from ..model.geometry import BufferType
    data = bytes(cg.data)
    v = tuple(cg.version)
    if len(v) != 3:
        raise ValueError("geometry version must be three numbers")
    return layout.GEOMETRY.pack(int(BufferType(cg.buffer_type)), int(cg.data_present),
                                v[0], v[1], v[2], len(data)) + data


_GEOMETRY_TYPES: dict = {}


def _geometry_types() -> tuple:
    """(CompressedGeometry, {u8: BufferType}, DataPresent, {u8: DataPresent}), made once."""
    if not _GEOMETRY_TYPES:
        from ..model.geometry import BufferType, CompressedGeometry, DataPresent
        _GEOMETRY_TYPES["t"] = (CompressedGeometry, {int(b): b for b in BufferType}, DataPresent, {})
    return _GEOMETRY_TYPES["t"]


def _dec_geometry(buf: bytes, pos: int, end: int, ctx: DecodeContext, what: str) -> tuple[Any, int]:
    cg_cls, buffer_types, present_cls, presents = _geometry_types()
    size = layout.GEOMETRY.size
    if pos + size > end:
        raise _short(pos, size, end, what)
    btype, present, v0, v1, v2, n = layout.GEOMETRY.unpack_from(buf, pos)
    buffer_type = buffer_types.get(btype)
    if buffer_type is None:
        raise FormatError(f"{what}: unknown buffer type {btype}", code="HW-E-HWB-ENUM",
                          where=at_byte(pos))
    start = pos + size
    if n > end - start:
        raise FormatError(f"{what}: {n} data bytes declared, {end - start} left in the record",
                          code="HW-E-HWB-COUNT", where=at_byte(pos + size - 4))
    flags = presents.get(present)
    if flags is None:
        flags = presents[present] = present_cls(present)
    cg = object.__new__(cg_cls)
    cg.__dict__.update(buffer_type=buffer_type, data_present=flags,
                       data=buf[start:start + n], version=(v0, v1, v2))
    return cg, start + n


def _genori(cls: type, translation: tuple, rotation: tuple, scale: float) -> Any:
    """A GenOri from already-exact decoded values, without its constructor's conversions."""
    g = object.__new__(cls)
    g.__dict__.update(translation=translation, rotation=rotation, scale=scale)
    return g


def _enum_maps(enum_cls: type) -> tuple[dict, dict]:
    """value->member and member->value lookups (an IntEnum's plain ints work as keys too)."""
    if enum_cls is None or not issubclass(enum_cls, Enum):
        raise InternalError("ENUM component without an Enum class")
    decode = {}
    encode: dict = {}
    for member in enum_cls:
        if not isinstance(member.value, int) or not 0 <= member.value <= 255:
            raise InternalError(f"{enum_cls.__name__}.{member.name}: enum values are stored as u8")
        decode[member.value] = member
        encode[member] = member.value
    return decode, encode


# --- the generator ---------------------------------------------------------------------------

class _Source:
    def __init__(self):
        self.lines: list[str] = []

    def add(self, line: str, indent: int = 1) -> None:
        self.lines.append("    " * indent + line)


def _compile(cls: type) -> KindCodec:
    """Generate, compile and return the codec of one node class (spec 6.1: components in order)."""
    comps = [(name, comp) for name, comp in fields_of(cls) if comp.ctype is not CType.CHILDREN]
    dc_fields = {f.name: f for f in dataclasses.fields(cls)}
    env: dict[str, Any] = {
        "_short": _short, "_nan": _nan, "_enc_str": _enc_str, "_dec_str": _dec_str,
        "_enc_bytes": _enc_bytes, "_dec_bytes": _dec_bytes, "_enc_ref": _enc_ref,
        "_dec_ref": _dec_ref, "_enc_refs": _enc_refs, "_dec_refs": _dec_refs,
        "_enc_f64_list": _enc_f64_list, "_dec_f64_list": _dec_f64_list,
        "_enc_bytes_list": _enc_bytes_list, "_dec_bytes_list": _dec_bytes_list,
        "_enc_records": _enc_records, "_dec_records": _dec_records,
        "_enc_ucoord": _enc_ucoord, "_dec_ucoord": _dec_ucoord,
        "_enc_geometry": _enc_geometry, "_dec_geometry": _dec_geometry,
        "_cls": cls, "_NO_REF": layout.NO_REF,
    }
    enc = _Source()
    dec = _Source()
    enc.add("def encode(node, index):", 0)
    enc.add("parts = []")
    dec.add("def decode(buf, pos, end, ctx):", 0)
    kwargs: list[str] = []
    post: list[str] = []

    # Consecutive fixed-size components are gathered into one struct run.
    run_codes: list[str] = []
    run_enc: list[str] = []       # expressions to pack
    run_pre: list[str] = []       # encode statements before the pack
    run_dec: list[str] = []       # decode statements after the unpack (use names v<k>)
    run_vars: list[str] = []
    run_floats: list[tuple[str, str]] = []  # (var, component name) NaN checks, encode side
    counter = [0]

    def fresh(n: int) -> list[str]:
        names = [f"v{counter[0] + k}" for k in range(n)]
        counter[0] += n
        return names

    def flush() -> None:
        if not run_codes:
            return
        codes = "".join(run_codes)
        sname = f"_S{len([k for k in env if k.startswith('_S')])}"
        env[sname] = struct.Struct(">" + codes)
        size = env[sname].size
        for line in run_pre:
            enc.add(line)
        if run_floats:
            cond = " or ".join(f"{v} != {v}" for v, _ in run_floats)
            names = ", ".join(sorted({c for _, c in run_floats}))
            enc.add(f"if {cond}: raise ValueError('NaN in {names}')")
        enc.add(f"parts.append({sname}.pack({', '.join(run_enc)}))")
        dec.add(f"if pos + {size} > end: raise _short(pos, {size}, end, {cls.__name__!r})")
        dec.add(f"{', '.join(run_vars)}, = {sname}.unpack_from(buf, pos)")
        for line in run_dec:
            dec.add(line)
        dec.add(f"pos += {size}")
        for lst in (run_codes, run_enc, run_pre, run_dec, run_vars, run_floats):
            lst.clear()

    for name, comp in comps:
        ct = comp.ctype
        what = f"{cls.__name__}.{name}"
        if ct in _FIXED:
            codes = _FIXED[ct]
            vs = fresh(len(codes))
            run_codes.append(codes)
            run_vars.extend(vs)
            if ct in _TUPLES:
                run_pre.append(f"{', '.join(vs)}, = node.{name}")
                run_enc.extend(vs)
                run_floats.extend((v, name) for v in vs)
                run_dec.append(f"if {' or '.join(f'{v} != {v}' for v in vs)}: "
                               f"raise _nan(pos, {what!r})")
                kwargs.append(f"{name}=({', '.join(vs)},)")
            elif ct is CType.GEN_ORI:
                from ..model.transform import GenOri
                env["_GenOri"] = GenOri
                env["_genori"] = _genori
                g = f"g_{name}"
                run_pre.append(f"{g} = node.{name}")
                run_pre.append(f"{', '.join(vs[0:3])}, = {g}.translation")
                run_pre.append(f"{', '.join(vs[3:7])}, = {g}.rotation")
                run_pre.append(f"{vs[7]} = {g}.scale")
                run_enc.extend(vs)
                run_floats.extend((v, name) for v in vs)
                run_dec.append(f"if {' or '.join(f'{v} != {v}' for v in vs)}: "
                               f"raise _nan(pos, {what!r})")
                kwargs.append(f"{name}=_genori(_GenOri, ({', '.join(vs[0:3])},), "
                              f"({', '.join(vs[3:7])},), {vs[7]})")
            elif ct in (CType.F32, CType.F64):
                (v,) = vs
                run_pre.append(f"{v} = node.{name}")
                run_enc.append(v)
                run_floats.append((v, name))
                run_dec.append(f"if {v} != {v}: raise _nan(pos, {what!r})")
                kwargs.append(f"{name}={v}")
            elif ct is CType.BOOL:
                (v,) = vs
                run_enc.append(f"(1 if node.{name} else 0)")
                run_dec.append(f"if {v} > 1: raise _bad_bool(pos, {what!r}, {v})")
                env["_bad_bool"] = _bad_bool
                kwargs.append(f"{name}=({v} == 1)")
            elif ct is CType.ENUM:
                (v,) = vs
                dmap, emap = _enum_maps(comp.enum)
                env[f"_ED_{name}"], env[f"_EE_{name}"] = dmap, emap
                env["_bad_enum"] = _bad_enum
                run_enc.append(f"_EE_{name}[node.{name}]")
                run_dec.append(f"{v} = _ED_{name}.get({v}, {v})")
                run_dec.append(f"if {v}.__class__ is int: raise _bad_enum(pos, {what!r}, {v})")
                kwargs.append(f"{name}={v}")
            elif ct is CType.FLAGS:
                (v,) = vs
                if comp.enum is None:
                    raise InternalError(f"{what}: FLAGS component without its IntFlag class")
                env[f"_FL_{name}"] = comp.enum
                env[f"_FC_{name}"] = {}
                run_enc.append(f"int(node.{name})")
                run_dec.append(f"{v}f = _FC_{name}.get({v})")
                run_dec.append(f"if {v}f is None: {v}f = _FC_{name}[{v}] = _FL_{name}({v})")
                kwargs.append(f"{name}={v}f")
            elif ct is CType.REF:
                (v,) = vs
                run_enc.append(f"_enc_ref(node.{name}, index)")
                run_dec.append(f"if {v} != _NO_REF: _dec_ref({v}, pos, ctx, {what!r})")
                kwargs.append(f"{name}=None")
                post.append(f"if {v} != _NO_REF: ctx.refs.append((node, {name!r}, {v}))")
            else:  # plain integers
                (v,) = vs
                run_enc.append(f"node.{name}")
                kwargs.append(f"{name}={v}")
            continue

        flush()
        (v,) = fresh(1)
        if ct is CType.STR:
            enc.add(f"parts.append(_enc_str(node.{name}))")
            dec.add(f"{v}, pos = _dec_str(buf, pos, end, ctx, {what!r})")
        elif ct is CType.BYTES:
            enc.add(f"parts.append(_enc_bytes(node.{name}))")
            dec.add(f"{v}, pos = _dec_bytes(buf, pos, end, ctx, {what!r})")
        elif ct is CType.REFS:
            enc.add(f"parts.append(_enc_refs(node.{name}, index))")
            dec.add(f"{v}, pos = _dec_refs(buf, pos, end, ctx, {what!r})")
            post.append(f"ctx.ref_lists.append((node, {name!r}, {v}))")
            kwargs.append(f"{name}=[]")
            continue
        elif ct is CType.RECORDS:
            env[f"_R_{name}"] = _record_struct(comp.layout or "")
            enc.add(f"parts.append(_enc_records(node.{name}, _R_{name}))")
            dec.add(f"{v}, pos = _dec_records(buf, pos, end, _R_{name}, {what!r})")
        elif ct is CType.F64_LIST:
            enc.add(f"parts.append(_enc_f64_list(node.{name}))")
            dec.add(f"{v}, pos = _dec_f64_list(buf, pos, end, {what!r})")
        elif ct is CType.BYTES_LIST:
            enc.add(f"parts.append(_enc_bytes_list(node.{name}))")
            dec.add(f"{v}, pos = _dec_bytes_list(buf, pos, end, ctx, {what!r})")
        elif ct is CType.UCOORD:
            enc.add(f"parts.append(_enc_ucoord(node.{name}))")
            dec.add(f"{v}, pos = _dec_ucoord(buf, pos, end, {what!r})")
        elif ct is CType.GEOMETRY:
            enc.add(f"parts.append(_enc_geometry(node.{name}))")
            dec.add(f"{v}, pos = _dec_geometry(buf, pos, end, ctx, {what!r})")
        else:
            raise InternalError(f"{what}: no .hwb encoding for component type {ct.value}")
        kwargs.append(f"{name}={v}")
    flush()

    enc.add("return b''.join(parts)")
    dec.add(f"if pos != end: raise _extra(pos, end, {cls.__name__!r})")
    env["_extra"] = _extra
    # Decoded values are already in the model's stored form (float32-exact floats, enum
    # members, tuples), so the node is made without re-running its coercion (speed).
    for extra in (f for f in dc_fields.values() if f.name not in dict(comps)):
        if extra.default is not dataclasses.MISSING:
            env[f"_D_{extra.name}"] = extra.default
            kwargs.append(f"{extra.name}=_D_{extra.name}")
        elif extra.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            env[f"_D_{extra.name}"] = extra.default_factory  # type: ignore[misc]
            kwargs.append(f"{extra.name}=_D_{extra.name}()")
        else:
            raise InternalError(f"{cls.__name__}.{extra.name} has no default")
    env["_new"] = object.__new__
    dec.add("node = _new(_cls)")
    dec.add(f"node.__dict__.update({', '.join(kwargs)})")
    for line in post:
        dec.add(line)
    dec.add("return node")
    return KindCodec(cls, "\n".join(enc.lines) + "\n", "\n".join(dec.lines) + "\n", env)


def _bad_bool(pos: int, what: str, value: int) -> FormatError:
    return FormatError(f"{what}: boolean byte is {value}, not 0 or 1", code="HW-E-HWB-BOOL",
                       where=at_byte(pos))


def _bad_enum(pos: int, what: str, value: int) -> FormatError:
    return FormatError(f"{what}: unknown enum value {value}", code="HW-E-HWB-ENUM",
                       where=at_byte(pos))


def _extra(pos: int, end: int, kind: str) -> FormatError:
    return FormatError(f"{kind} record has {end - pos} bytes after its last component",
                       code="HW-E-HWB-EXTRA", where=at_byte(pos))


def describe_encode_error(node: Any, exc: Exception) -> str:
    """Which component of `node` could not be encoded, for the error message."""
    for name, comp in fields_of(node):
        value = getattr(node, name, None)
        if comp.ctype in (CType.F32, CType.F64) and isinstance(value, float) and math.isnan(value):
            return f"component {name} is NaN"
        if comp.ctype in _FIXED and comp.ctype not in (CType.GEN_ORI, CType.REF):
            codes = _FIXED[comp.ctype]
            try:
                if comp.ctype is CType.ENUM:
                    _enum_maps(comp.enum)[1][value]
                elif comp.ctype in _TUPLES:
                    struct.pack(">" + codes, *value)
                else:
                    struct.pack(">" + codes, int(value) if comp.ctype is CType.FLAGS else value)
            except Exception as inner:  # noqa: BLE001 - diagnosing one value
                return f"component {name} = {value!r} does not fit {comp.ctype.value} ({inner})"
    return f"{type(exc).__name__}: {exc}"

