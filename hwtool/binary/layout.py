"""Byte layout constants of `.hwb` (docs/hwb-format.md is the full description).

Everything is big-endian, like Java byte code and the compressed-geometry
stream (spec 12).  A file is a header, the node records in pre-order, and a
CRC-32 trailer over everything before it.
"""

from __future__ import annotations

import struct

MAGIC = b"HWB\x00"
VERSION_MAJOR = 1
VERSION_MINOR = 0

# magic, major, minor, node count, root count
HEADER = struct.Struct(">4sHHII")
# kind id, child count, payload length
RECORD = struct.Struct(">HII")
TRAILER = struct.Struct(">I")  # CRC-32 (zlib / IEEE 802.3) of all preceding bytes

U8 = struct.Struct(">B")
U32 = struct.Struct(">I")
# buffer type, data-present bits, version major, minor, minor-minor, data length
GEOMETRY = struct.Struct(">BBBBBI")

NO_REF = 0xFFFFFFFF  # a REF component that points at nothing
UCOORD_AXIS_BYTES = 32  # one signed 256-bit two's-complement fixed-point number

MIN_FILE = HEADER.size + TRAILER.size
