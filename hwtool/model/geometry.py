"""The Geometry component of a Geom: compressed geometry in its transport form (spec 12).

A Geom keeps the compressed-geometry bytes verbatim plus the few header fields
Java 3D keeps beside a stream (compressed-geometry.md section 12): the stream
version, the buffer type and the data-present bits.  The positions in the
stream live in the normalized cube; the bounding-box centre and scale that
undo the normalization are the Geom's Transform (spec 12.13.3).  Decoding to
numpy arrays happens on demand in `hwtool.compress`.
"""

from __future__ import annotations

import dataclasses
from enum import IntEnum, IntFlag


class BufferType(IntEnum):
    """Java 3D header numbering (compressed-geometry.md section 12)."""

    POINT = 0
    LINE = 1
    TRIANGLE = 2


class DataPresent(IntFlag):
    """bufferDataPresent bits; TEXCOORDS is HoloWeb's tex mode (ARCHITECTURE.md)."""

    NONE = 0
    NORMALS = 1
    COLORS = 2
    ALPHA = 4
    TEXCOORDS = 8


@dataclasses.dataclass(eq=False)
class CompressedGeometry:
    buffer_type: BufferType = BufferType.TRIANGLE
    data_present: DataPresent = DataPresent.NONE
    data: bytes = b""
    version: tuple[int, int, int] = (1, 0, 2)

    def decode(self):
        """Decode to numpy arrays (`hwtool.compress.decoder.DecodedGeometry`)."""
        from ..compress.decoder import decode
        return decode(self)
