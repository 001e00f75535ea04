"""Opening a glTF 2.0 asset: the GLB container, the JSON, and the buffers and images it names.

The GLB container is parsed here (not by pygltflib, which trusts declared
lengths and raises assorted exceptions): every structural problem is a
one-line `FormatError` with a glTF-Validator-like code and a byte offset.
The JSON is checked against pygltflib's typed schema (its dataclasses' field
annotations, kept as data in `gltf_schema` and walked directly: decoding through
dataclasses_json costs about 3 ms per node, 17 of 24 s for a 5,000-node file, and
importing pygltflib 45 ms), so a value of the wrong type is a FormatError with its
JSON pointer.  Buffers and images come from the GLB BIN chunk, ``data:``
URIs, or files that must lie inside the input's folder unless
`ConvertOptions.allow_external`; network URIs are never fetched.
"""

from __future__ import annotations

import base64
import binascii
import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote

from ..diagnostics import Diagnostics
from ..errors import FormatError, at_byte, at_line
from ..inputfile import read_input_bytes
from ..options import ConvertOptions

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942


@dataclass
class Asset:
    """An opened glTF asset: its JSON (schema-checked) and its buffers' bytes."""

    raw: dict
    buffers: list[bytes] = field(default_factory=list)
    folder: Path = Path(".")
    path: Path = Path(".")
    max_elements: int = 100_000_000  # accessor count cap (ConvertOptions.limits.max_vertices)


def open_asset(path: Path, options: ConvertOptions, diag: Diagnostics) -> Asset:
    """Read `path` (.gltf or .glb) with its buffers; raises FormatError/HwIOError."""
    data = read_input_bytes(path)
    bin_chunk = None
    if data[:4] == GLB_MAGIC:
        text, bin_chunk = _split_glb(data, diag)
    else:
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise FormatError("glTF JSON is not UTF-8", code="HW-E-GLTF-JSON",
                              where=at_byte(exc.start)) from None
    raw = _parse_json(text)
    check_schema(raw)
    asset = Asset(raw, [], path.parent.resolve(), path, options.limits.max_vertices)
    asset.buffers = [_load_buffer(asset, i, b, bin_chunk, options)
                     for i, b in enumerate(raw.get("buffers") or [])]
    return asset


def _split_glb(data: bytes, diag: Diagnostics) -> tuple[str, bytes | None]:
    if len(data) < 12:
        raise FormatError("GLB header is truncated", code="HW-E-GLB-HEADER", where=at_byte(len(data)))
    _, version, length = struct.unpack_from("<4sII", data, 0)
    if version != 2:
        raise FormatError(f"GLB version {version} is not 2", code="HW-E-GLB-VERSION", where=at_byte(4))
    if length != len(data):
        if length > len(data):
            raise FormatError(f"GLB declares {length} bytes but the file has {len(data)}",
                              code="HW-E-GLB-LENGTH", where=at_byte(8))
        diag.warn("HW-W-GLB-EXTRA-DATA", f"{len(data) - length} bytes after the GLB end ignored",
                  at_byte(length))
    offset, json_text, bin_chunk = 12, None, None
    while offset < length:
        if offset + 8 > length:
            raise FormatError("GLB chunk header is truncated", code="HW-E-GLB-CHUNK", where=at_byte(offset))
        chunk_len, chunk_type = struct.unpack_from("<II", data, offset)
        start = offset + 8
        if start + chunk_len > length:
            raise FormatError(f"GLB chunk of {chunk_len} bytes runs past the end", code="HW-E-GLB-CHUNK",
                              where=at_byte(offset))
        body = data[start:start + chunk_len]
        if json_text is None:
            if chunk_type != CHUNK_JSON:
                raise FormatError("first GLB chunk is not JSON", code="HW-E-GLB-CHUNK", where=at_byte(offset))
            try:
                json_text = body.decode("utf-8-sig")
            except UnicodeDecodeError as exc:
                raise FormatError("GLB JSON chunk is not UTF-8", code="HW-E-GLTF-JSON",
                                  where=at_byte(start + exc.start)) from None
        elif chunk_type == CHUNK_BIN:
            if bin_chunk is not None:
                raise FormatError("GLB has two BIN chunks", code="HW-E-GLB-CHUNK", where=at_byte(offset))
            bin_chunk = body
        else:
            diag.warn("HW-W-GLB-UNKNOWN-CHUNK", f"unknown GLB chunk type 0x{chunk_type:08x} ignored",
                      at_byte(offset))
        offset = start + ((chunk_len + 3) & ~3)
    if json_text is None:
        raise FormatError("GLB has no JSON chunk", code="HW-E-GLB-CHUNK", where=at_byte(12))
    return json_text, bin_chunk


def _parse_json(text: str) -> dict:
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"invalid JSON: {exc.msg}", code="HW-E-GLTF-JSON",
                          where=at_line(exc.lineno, exc.colno)) from None
    except RecursionError:
        raise FormatError("JSON nested too deeply", code="HW-E-GLTF-JSON") from None
    if not isinstance(raw, dict):
        raise FormatError("glTF JSON is not an object", code="HW-E-GLTF-SCHEMA", where="/")
    asset = raw.get("asset")
    if not isinstance(asset, dict) or not isinstance(asset.get("version"), str):
        raise FormatError("missing asset.version", code="HW-E-GLTF-SCHEMA", where="/asset")
    if not asset["version"].startswith("2"):
        raise FormatError(f"glTF version {asset['version']!r} is not 2.x", code="HW-E-GLTF-VERSION",
                          where="/asset/version")
    for key in ("nodes", "meshes", "accessors", "bufferViews", "buffers", "materials", "textures",
                "images", "samplers", "animations", "skins", "cameras", "scenes"):
        if key in raw and not isinstance(raw[key], list):
            raise FormatError(f"'{key}' is not an array", code="HW-E-GLTF-SCHEMA", where=f"/{key}")
        for i, item in enumerate(raw.get(key) or []):
            if not isinstance(item, dict):
                raise FormatError(f"{key}[{i}] is not an object", code="HW-E-GLTF-SCHEMA",
                                  where=f"/{key}/{i}")
    return raw


def check_schema(raw: dict) -> None:
    """Check every value's JSON type against pygltflib's GLTF2 dataclass annotations
    (`gltf_schema.SCHEMA`, their copy as data)."""
    from .gltf_schema import ROOT, SCHEMA
    stack = [(raw, ROOT, None, "")]
    while stack:
        value, kind, parent, key = stack.pop()
        if isinstance(kind, tuple):
            wrapper, sub = kind
            if wrapper == "optional":
                if value is not None:
                    stack.append((value, sub, parent, key))
            else:  # "list"
                _expect(isinstance(value, list), "an array", parent, key)
                here = (parent, key)
                stack.extend((v, sub, here, i) for i, v in enumerate(value))
        elif kind in SCHEMA:  # an object with typed fields
            _expect(isinstance(value, dict), "an object", parent, key)
            fields = SCHEMA[kind]
            here = (parent, key)
            stack.extend((value[k], fields[k], here, k) for k in value if k in fields)
        elif kind == "object":
            _expect(isinstance(value, dict), "an object", parent, key)
        elif kind == "attributes":  # semantic name -> accessor index
            _expect(isinstance(value, dict), "an object", parent, key)
            for k, v in value.items():
                _expect(isinstance(v, int) and not isinstance(v, bool), "an accessor index", (parent, key), k)
        elif kind != "any":
            ok, what = _SCALARS[kind](value)
            _expect(ok, what, parent, key)


_SCALARS = {
    "bool": lambda v: (isinstance(v, bool), "true or false"),
    "int": lambda v: (isinstance(v, int) and not isinstance(v, bool), "an integer"),
    "float": lambda v: (isinstance(v, (int, float)) and not isinstance(v, bool), "a number"),
    "str": lambda v: (isinstance(v, str), "a string"),
}


def _where(parent, key) -> str:
    """The JSON pointer of a checked value, made only for an error message."""
    parts = []
    while parent is not None:
        parts.append(str(key))
        parent, key = parent
    return "".join(f"/{p}" for p in reversed(parts))


def _expect(ok: bool, what: str, parent, key) -> None:
    if not ok:
        raise FormatError(f"expected {what}", code="HW-E-GLTF-SCHEMA", where=_where(parent, key) or "/")


def _load_buffer(asset: Asset, index: int, buf: dict, bin_chunk: bytes | None,
                 options: ConvertOptions) -> bytes:
    where = f"/buffers/{index}"
    length = buf.get("byteLength")
    if not isinstance(length, int) or length < 0:
        raise FormatError("buffer has no valid byteLength", code="HW-E-GLTF-SCHEMA", where=where)
    uri = buf.get("uri")
    if uri is None:
        if index != 0 or bin_chunk is None:
            raise FormatError("buffer without uri needs the GLB BIN chunk", code="HW-E-GLTF-BUFFER",
                              where=where)
        data = bin_chunk
    else:
        data = resolve_uri(asset, uri, options, where)
    if len(data) < length:
        raise FormatError(f"buffer holds {len(data)} bytes, byteLength says {length}",
                          code="HW-E-GLTF-BUFFER-LENGTH", where=where)
    return data


def resolve_uri(asset: Asset, uri, options: ConvertOptions, where: str) -> bytes:
    """Bytes of a buffer or image URI: data URI, or a file inside the input's folder."""
    if not isinstance(uri, str):
        raise FormatError("uri is not a string", code="HW-E-GLTF-SCHEMA", where=where)
    if uri.startswith("data:"):
        head, _, payload = uri.partition(",")
        try:
            if head.endswith(";base64"):
                return base64.b64decode(payload, validate=False)
            return unquote(payload).encode("latin-1")
        except (binascii.Error, ValueError, UnicodeEncodeError):
            raise FormatError("data URI is not valid base64", code="HW-E-GLTF-URI", where=where) from None
    if "://" in uri:
        raise FormatError(f"network URI '{uri}' is never fetched", code="HW-E-GLTF-URI-REMOTE", where=where)
    name = unquote(uri)
    if "\x00" in name:  # pathlib's ValueError ("embedded null byte") was a location-less schema error
        raise FormatError("referenced file name holds a NUL byte: no such file", code="HW-E-GLTF-URI-MISSING",
                          where=where)
    target = (asset.folder / name).resolve()
    if not options.allow_external and not target.is_relative_to(asset.folder):
        raise FormatError(f"'{uri}' lies outside the input's folder (use --allow-external)",
                          code="HW-E-GLTF-URI-EXTERNAL", where=where)
    if target.exists() and not target.is_file():  # reading a pipe waits for ever, /dev/zero never ends
        raise FormatError(f"referenced file '{uri}' is not a regular file (a pipe, a device or a folder)",
                          code="HW-E-GLTF-URI-MISSING", where=where)
    try:
        return target.read_bytes()
    except FileNotFoundError:
        raise FormatError(f"referenced file '{uri}' does not exist", code="HW-E-GLTF-URI-MISSING",
                          where=where) from None
    except (IsADirectoryError, PermissionError, OSError) as exc:
        raise FormatError(f"referenced file '{uri}' cannot be read ({exc.strerror})",
                          code="HW-E-GLTF-URI-MISSING", where=where) from None
