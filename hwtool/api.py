"""Library entry points the command line calls: read, write and convert scenes.

Every function here takes paths and an options object and returns data (a
`Scene`, statistics); none prints.  Errors are `HwError`s carrying the file.
"""

from __future__ import annotations

from pathlib import Path

from . import formats
from .diagnostics import Diagnostics
from .errors import HwError, HwIOError
from .model.scene import Scene
from .options import ConvertOptions


COMPRESSED_INPUTS = ("hwb", "hwt", "cg")  # formats whose geometry arrives as compressed streams


def read_scene(path: str | Path, options: ConvertOptions | None = None,
               diag: Diagnostics | None = None) -> Scene:
    """Read any supported input into a Scene (format from magic bytes, then extension)."""
    path = Path(path)
    options = options or ConvertOptions()
    diag = diag if diag is not None else Diagnostics()
    fmt = formats.input_format(path)
    try:
        return formats.load(fmt.reader)(path, options, diag)
    except HwError as exc:
        raise exc.with_file(str(path))
    except PermissionError as exc:
        raise HwIOError("permission denied", code="HW-E-IO-PERMISSION", file=str(path)) from exc
    except FileNotFoundError as exc:
        raise HwIOError(f"no such file: {exc.filename}", code="HW-E-IO-MISSING", file=str(path)) from exc


def write_scene(scene: Scene, path: str | Path, options: ConvertOptions | None = None,
                diag: Diagnostics | None = None, format_name: str | None = None) -> dict:
    """Write a Scene in the format of `path`'s extension (or `format_name`)."""
    path = Path(path)
    options = options or ConvertOptions()
    diag = diag if diag is not None else Diagnostics()
    fmt = formats.output_format(path, format_name)
    try:
        return formats.load(fmt.writer)(scene, path, options, diag) or {}
    except HwError as exc:
        raise exc.with_file(str(path))
    except OSError as exc:  # a writer's own temporary file (usd-core's), as atomic_write says it
        raise HwIOError(f"cannot write: {exc.strerror or exc}", code="HW-E-IO-WRITE", file=str(path)) from exc


def convert(source: str | Path, target: str | Path, options: ConvertOptions | None = None,
            diag: Diagnostics | None = None, format_name: str | None = None) -> dict:
    """Read `source`, write `target`; returns the writer's statistics."""
    options = options or ConvertOptions()
    diag = diag if diag is not None else Diagnostics()
    formats.output_format(Path(target), format_name)  # fail on a bad target before reading
    scene = read_scene(source, options, diag)
    extra = {}
    if options.given_bits and formats.input_format(Path(source)).name in COMPRESSED_INPUTS:
        from .optimize.requantize import requantize
        extra["requantized"] = requantize(scene, options, diag)
    lod_stats = None
    if options.lod or options.lod_error:
        from .optimize.lod import build_lods
        lod_stats = build_lods(scene, options, diag)
    stats = write_scene(scene, target, options, diag, format_name)
    if lod_stats is not None:
        extra["lod"] = lod_stats
    return {**stats, **extra}
