"""Java 3D's `.cg` container, CompressedGeometryFile (compressed-geometry.md section 13).

Big-endian: a 32-byte header (magic 0xBADDFAB4, the stream version as three
int32, the object count, 4 zero bytes, the int64 file offset of the
directory), the object blocks back to back (int32 size, int32 descriptor, the
stream bytes), then the directory of int64 block offsets at an 8-byte aligned
offset.  The container stores neither bounds nor any transform, so a scene read
from `.cg` has identity transforms (positions stay in the normalized cube) and
writing one drops every Geom's transform, with a warning.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import write_bytes
from ..errors import FormatError, HwIOError, at_byte
from ..model.geometry import BufferType, CompressedGeometry, DataPresent

MAGIC = 0xBADDFAB4
HEADER_SIZE = 32
BLOCK_HEADER_SIZE = 8
FIRST_VERSION = (1, 0, 0)

# descriptor bits (section 13) <-> header fields (section 12)
_TYPE_OF_DESCRIPTOR = {1: BufferType.POINT, 2: BufferType.LINE, 3: BufferType.TRIANGLE}
_DESC_NORMALS, _DESC_COLORS, _DESC_ALPHA = 0x04, 0x08, 0x10


@dataclass
class CgFile:
    version: tuple[int, int, int] = FIRST_VERSION
    objects: list[CompressedGeometry] = field(default_factory=list)
    trailing_bytes: int = 0          # bytes after the directory (Java 3D writes none)


def descriptor_of(cg: CompressedGeometry) -> int:
    desc = int(cg.buffer_type) + 1
    present = DataPresent(cg.data_present)
    if present & DataPresent.NORMALS:
        desc |= _DESC_NORMALS
    if present & DataPresent.COLORS:
        desc |= _DESC_COLORS
    if present & DataPresent.ALPHA:
        desc |= _DESC_ALPHA
    return desc


def parse_cg(data: bytes, max_objects: int = 1 << 24) -> CgFile:
    """Parse a whole `.cg` file; every inconsistency is a FormatError with the byte offset."""
    size = len(data)
    if size < HEADER_SIZE:
        raise FormatError(f"file too short for the .cg header ({size} of {HEADER_SIZE} bytes)",
                          code="HW-E-CG-TRUNCATED", where=at_byte(size))
    magic, major, minor, minor_minor, count, _pad, directory = struct.unpack_from(">IiiiiIq", data, 0)
    if magic != MAGIC:
        raise FormatError(f"not a .cg file (magic 0x{magic:08x}, expected 0x{MAGIC:08x})",
                          code="HW-E-CG-MAGIC", where=at_byte(0))
    if count < 0 or count > max_objects:
        raise FormatError(f"bad object count {count}", code="HW-E-CG-COUNT", where=at_byte(16))
    if directory < HEADER_SIZE or directory + 8 * count > size:
        raise FormatError(f"directory at byte {directory} with {count} entries does not fit the "
                          f"{size}-byte file", code="HW-E-CG-TRUNCATED", where=at_byte(24))
    version = (major, minor, minor_minor)
    if min(version) < 0:
        raise FormatError(f"negative version {major}.{minor}.{minor_minor}", code="HW-E-CG-VERSION",
                          where=at_byte(4))
    out = CgFile(version=version, trailing_bytes=size - (directory + 8 * count))
    block_end = HEADER_SIZE      # blocks are back to back in directory order (section 13)
    for k in range(count):
        entry_at = directory + 8 * k
        (offset,) = struct.unpack_from(">q", data, entry_at)
        if offset < HEADER_SIZE or offset + BLOCK_HEADER_SIZE > directory:
            raise FormatError(f"object {k} at byte {offset} is outside the block area",
                              code="HW-E-CG-OFFSET", where=at_byte(entry_at))
        if offset < block_end:
            # shared or overlapping blocks: 60,000 entries naming one 500 KB block asked for 30 GB
            raise FormatError(f"object {k} at byte {offset} overlaps the block before it (which ends at "
                              f"byte {block_end}); blocks are back to back", code="HW-E-CG-OFFSET",
                              where=at_byte(entry_at))
        length, desc = struct.unpack_from(">ii", data, offset)
        if length < 0 or offset + BLOCK_HEADER_SIZE + length > directory:
            raise FormatError(f"object {k}: {length} stream bytes run past the block area",
                              code="HW-E-CG-TRUNCATED", where=at_byte(offset))
        buffer_type = _TYPE_OF_DESCRIPTOR.get(desc & 3)
        if buffer_type is None or desc & ~0x1F:
            raise FormatError(f"object {k}: bad block descriptor 0x{desc:x}", code="HW-E-CG-DESCRIPTOR",
                              where=at_byte(offset + 4))
        present = DataPresent.NONE
        if desc & _DESC_NORMALS:
            present |= DataPresent.NORMALS
        if desc & _DESC_COLORS:
            present |= DataPresent.COLORS
        if desc & _DESC_ALPHA:
            present |= DataPresent.ALPHA
        start = offset + BLOCK_HEADER_SIZE
        block_end = start + length
        out.objects.append(CompressedGeometry(buffer_type=buffer_type, data_present=present,
                                              data=bytes(data[start:start + length]), version=version))
    return out


def build_cg(objects: list[CompressedGeometry]) -> bytes:
    """Bytes of a `.cg` file holding `objects` (version = the highest of theirs, at least 1.0.0)."""
    version = max([FIRST_VERSION] + [tuple(int(v) for v in cg.version) for cg in objects])
    blocks = bytearray()
    offsets = []
    for cg in objects:
        offsets.append(HEADER_SIZE + len(blocks))
        blocks += struct.pack(">ii", len(cg.data), descriptor_of(cg)) + bytes(cg.data)
    blocks += bytes((-(HEADER_SIZE + len(blocks))) % 8)
    directory = HEADER_SIZE + len(blocks)
    header = struct.pack(">IiiiiIq", MAGIC, *version, len(objects), 0, directory)
    return header + bytes(blocks) + b"".join(struct.pack(">q", o) for o in offsets)


def read_cg(path) -> CgFile:
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise HwIOError(f"cannot read: {e.strerror}", file=str(path)) from e
    try:
        return parse_cg(data)
    except FormatError as e:
        raise e.with_file(str(path))


def read_scene(path, options, diag):
    """Registry reader: each object becomes a Geom under a Group under an HRoot."""
    from ..model import Geom, Group, HRoot, Scene
    cg = read_cg(path)
    if cg.trailing_bytes:
        diag.warn("HW-W-CG-TRAILING", f"ignored {cg.trailing_bytes} bytes after the .cg directory")
    stem = Path(path).stem
    geoms = [Geom(name=f"{stem}_{k}", geometry=obj) for k, obj in enumerate(cg.objects)]
    return Scene([HRoot(children=[Group(name=stem, children=geoms)])])


def write_scene(scene, path, options, diag) -> dict:
    """Registry writer: every Geom's stream as one object, in scene order."""
    from ..model import Geom
    from ..model.node import children_of
    geoms, dropped_kinds, moved = [], set(), 0
    stack = list(reversed(scene.roots))
    seen = set()
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        transform = getattr(node, "transform", None)
        if transform is not None and not transform.is_identity():
            moved += 1
        if isinstance(node, Geom):
            geoms.append(node)
        elif not children_of(node) and type(node).__name__ not in ("HRoot", "Group"):
            dropped_kinds.add(type(node).__name__)
        stack.extend(reversed(children_of(node)))
    if moved:
        diag.warn("HW-W-CG-TRANSFORM-DROPPED", f".cg stores no transforms: dropped {moved} node "
                  "transform(s); streams stay in their normalized coordinates")
    if dropped_kinds:
        diag.warn("HW-W-CG-NODES-DROPPED", ".cg holds only geometry: dropped "
                  + ", ".join(sorted(dropped_kinds)))
    if any(DataPresent(g.geometry.data_present) & DataPresent.TEXCOORDS for g in geoms):
        diag.warn("HW-W-CG-TEXCOORDS-FLAG", ".cg descriptors have no texture-coordinate bit; "
                  "the streams keep their tex state")
    data = build_cg([g.geometry for g in geoms])
    write_bytes(path, data)
    return {"objects": len(geoms), "bytes": len(data)}
