"""The format registry: which module reads or writes which file type.

Formats are chosen from the output's extension, and for input from the magic
bytes first, then the extension (ARCHITECTURE.md, CONTRACT.md "Commands").
Readers and writers are named as ``"module:function"`` and imported only when
used, so `hwtool --help` and `hwtool inspect` stay fast.

A reader is ``read(path: Path, options: ConvertOptions, diag: Diagnostics) -> Scene``.
A writer is ``write(scene: Scene, path: Path, options: ConvertOptions, diag: Diagnostics) -> dict``
(the dict is writer statistics for the report); it writes atomically
(`hwtool.atomic`), and ``-`` as path means stdout where the format allows it.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .errors import HwIOError, UsageError


@dataclass(frozen=True)
class Format:
    name: str
    extensions: tuple[str, ...]
    reader: str | None
    writer: str | None
    magic: tuple[bytes, ...] = ()
    description: str = ""


FORMATS: tuple[Format, ...] = (
    Format("hwb", (".hwb",), "hwtool.binary.reader:read_file", "hwtool.binary.writer:write_file",
           (b"HWB\x00",), "HoloWeb binary"),
    Format("hwt", (".hwt",), "hwtool.text.parser:read_file", "hwtool.text.writer:write_file",
           (b"#HWT", b"hwt "), "HoloWeb text"),
    Format("cg", (".cg",), "hwtool.compress.cgfile:read_scene", "hwtool.compress.cgfile:write_scene",
           (b"\xba\xdd\xfa\xb4",), "Java 3D CompressedGeometryFile"),
    Format("glb", (".glb",), "hwtool.importers.gltf:read", "hwtool.exporters.gltf:write_glb",
           (b"glTF",), "glTF 2.0 binary"),
    Format("gltf", (".gltf",), "hwtool.importers.gltf:read", "hwtool.exporters.gltf:write_gltf",
           (), "glTF 2.0 JSON"),
    Format("obj", (".obj",), "hwtool.importers.obj:read", "hwtool.exporters.obj:write",
           (), "Wavefront OBJ (+MTL)"),
    Format("usd", (".usd", ".usda", ".usdc", ".usdz"), "hwtool.importers.usd_stage:read",
           "hwtool.exporters.usd:write", (b"PXR-USDC", b"#usda"), "Pixar USD"),
    Format("mesh", (".ply", ".stl", ".off"), "hwtool.importers.plainmesh:read", None,
           (b"ply\n", b"ply\r\n", b"OFF"), "plain triangle meshes"),
)


def _by_extension(path: Path) -> Format | None:
    suffix = path.suffix.lower()
    for fmt in FORMATS:
        if suffix in fmt.extensions:
            return fmt
    return None


def _sniff(path: Path) -> Format | None:
    try:
        with open(path, "rb") as handle:
            head = handle.read(16)
    except OSError:
        return None
    for fmt in FORMATS:
        if any(head.startswith(m) for m in fmt.magic):
            return fmt
    if head[:2] == b"PK" and path.suffix.lower() == ".usdz":
        return _by_extension(path)
    return None


def input_format(path: Path) -> Format:
    """The format of an input file: its magic bytes, else its extension."""
    if not path.exists():
        raise HwIOError("no such file", code="HW-E-IO-MISSING", file=str(path))
    if path.is_dir():
        raise HwIOError("is a directory, not a file", code="HW-E-IO-MISSING", file=str(path))
    if not path.is_file():  # a device or a pipe: reading it may never end (/dev/zero)
        raise HwIOError("is not a regular file", code="HW-E-IO-MISSING", file=str(path))
    fmt = _sniff(path)
    ext_fmt = _by_extension(path)
    # Magic wins, except where two registered formats share it (e.g. text formats).
    fmt = fmt or ext_fmt
    if fmt is None or fmt.reader is None:
        raise UsageError(f"cannot read files of type '{path.suffix or '(none)'}'; "
                         f"readable: {', '.join(readable_extensions())}",
                         code="HW-E-FORMAT-UNKNOWN", file=str(path))
    return fmt


def output_format(path: Path, override: str | None = None) -> Format:
    """The format of an output path from its extension (or an explicit name)."""
    fmt = next((f for f in FORMATS if f.name == override), None) if override else _by_extension(path)
    if fmt is None or fmt.writer is None:
        raise UsageError(f"cannot write files of type '{override or path.suffix or '(none)'}'; "
                         f"writable: {', '.join(writable_extensions())}",
                         code="HW-E-FORMAT-UNKNOWN", file=str(path))
    return fmt


def load(spec: str) -> Callable:
    module, _, function = spec.partition(":")
    return getattr(importlib.import_module(module), function)


def readable_extensions() -> list[str]:
    return [e for f in FORMATS if f.reader for e in f.extensions]


def writable_extensions() -> list[str]:
    return [e for f in FORMATS if f.writer for e in f.extensions]
