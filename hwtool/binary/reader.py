"""Read `.hwb` bytes into a Scene (docs/hwb-format.md; spec 6.1, 14.3).

Hostile input is the normal case here (CONTRACT.md, "Hostile and broken
input"): every declared count is checked against the bytes that remain before
anything is allocated, the tree is rebuilt with an explicit stack (no
recursion), the caps of `hwtool.options.Limits` apply, and the only exceptions
that leave are `HwError`s with a byte offset.  Records of kinds this hwtool
does not know are kept as `UnknownNode`s and written back unchanged.
"""

from __future__ import annotations

import zlib
from pathlib import Path

from ..errors import FormatError, HwError, LimitError, UnsupportedError, ValidationError, at_byte, at_node
from ..inputfile import read_input_bytes
from ..model.scene import Scene
from ..options import Limits
from . import layout
from .codec import DecodeContext, codec_for
from .structure import UnknownNode, gc_paused, has_children, instance_cycle


def from_bytes(data: bytes | bytearray | memoryview, limits: Limits | None = None) -> Scene:
    """Decode a whole `.hwb` file.  Raises FormatError / LimitError / UnsupportedError."""
    with gc_paused():
        return _decode(bytes(data), limits or Limits())


def _decode(buf: bytes, limits: Limits) -> Scene:
    from ..model.node import KINDS_BY_ID

    size = len(buf)
    if size < layout.MIN_FILE:
        if not layout.MAGIC.startswith(buf[:4]):
            raise FormatError("not a .hwb file (bad magic)", code="HW-E-HWB-MAGIC", where=at_byte(0))
        raise FormatError(f"file of {size} bytes is shorter than the {layout.MIN_FILE}-byte "
                          "header and trailer", code="HW-E-HWB-SHORT", where=at_byte(size))
    magic, major, minor, count, root_count = layout.HEADER.unpack_from(buf, 0)
    if magic != layout.MAGIC:
        raise FormatError("not a .hwb file (bad magic)", code="HW-E-HWB-MAGIC", where=at_byte(0))
    if (major, minor) != (layout.VERSION_MAJOR, layout.VERSION_MINOR):
        raise UnsupportedError(f".hwb version {major}.{minor}; this hwtool reads "
                               f"{layout.VERSION_MAJOR}.{layout.VERSION_MINOR}",
                               code="HW-E-HWB-VERSION", where=at_byte(4))
    body_end = size - layout.TRAILER.size
    if count * layout.RECORD.size > body_end - layout.HEADER.size:
        raise FormatError(f"file declares {count} nodes, but {body_end - layout.HEADER.size} "
                          f"bytes cannot hold that many {layout.RECORD.size}-byte records",
                          code="HW-E-HWB-COUNT", where=at_byte(8))
    if count > limits.max_nodes:
        raise LimitError(f"file declares {count} nodes; the cap is {limits.max_nodes}",
                         code="HW-E-LIMIT-NODES", where=at_byte(8))
    if root_count > count or (count and not root_count):
        raise FormatError(f"file declares {root_count} roots for {count} nodes",
                          code="HW-E-HWB-COUNT", where=at_byte(12))

    ctx = DecodeContext(node_count=count, max_string_bytes=limits.max_string_bytes)
    roots: list = []
    nodes: list = []
    parents: list[int] = []
    lists = [roots]            # the child list being filled at each depth
    remaining = [root_count]   # how many more records go into it
    owners = [-1]              # pre-order index of the node owning that list
    max_depth = limits.max_depth
    record = layout.RECORD
    rsize = record.size
    codecs: dict[int, object] = {}
    pos = layout.HEADER.size
    for i in range(count):
        while not remaining[-1]:
            lists.pop()
            remaining.pop()
            owners.pop()
            if not remaining:
                raise FormatError(f"record {i} lies outside the tree the roots declare",
                                  code="HW-E-HWB-TREE", where=at_byte(pos))
        if pos + rsize > body_end:
            raise FormatError(f"truncated: record {i} of {count} is missing",
                              code="HW-E-HWB-SHORT", where=at_byte(pos))
        kind_id, child_count, length = record.unpack_from(buf, pos)
        start = pos + rsize
        end = start + length
        if end > body_end:
            raise FormatError(f"truncated: record {i} declares {length} bytes, "
                              f"{body_end - start} remain", code="HW-E-HWB-SHORT",
                              where=at_byte(pos + 6))
        codec = codecs.get(kind_id)
        if codec is None:
            cls = KINDS_BY_ID.get(kind_id)
            codec = codecs[kind_id] = codec_for(cls) if cls is not None else False
        if codec is False:
            node = UnknownNode(kind_id=kind_id, payload=buf[start:end])
        else:
            try:
                node = codec.decode(buf, start, end, ctx)
            except (ValueError, TypeError) as exc:
                raise FormatError(f"record {i} ({codec.cls.__name__}) is invalid: {exc}",
                                  code="HW-E-HWB-VALUE", where=at_byte(start)) from None
            if child_count and not has_children(codec.cls):
                raise FormatError(f"record {i} ({codec.cls.__name__}) is not a group kind "
                                  f"but declares {child_count} children",
                                  code="HW-E-HWB-TREE", where=at_byte(pos + 2))
        lists[-1].append(node)
        remaining[-1] -= 1
        nodes.append(node)
        parents.append(owners[-1])
        if child_count:
            if child_count > count - i - 1:
                raise FormatError(f"record {i} declares {child_count} children, only "
                                  f"{count - i - 1} records follow", code="HW-E-HWB-TREE",
                                  where=at_byte(pos + 2))
            if len(remaining) > max_depth:
                raise LimitError(f"nesting deeper than {max_depth} levels",
                                 code="HW-E-LIMIT-DEPTH", where=at_byte(pos))
            lists.append(node.children)
            remaining.append(child_count)
            owners.append(i)
        pos = end
    if any(remaining):
        raise FormatError(f"the tree declares {sum(remaining)} more nodes than the file's "
                          f"{count}", code="HW-E-HWB-TREE", where=at_byte(pos))
    if pos != body_end:
        raise FormatError(f"{body_end - pos} bytes after the last record",
                          code="HW-E-HWB-TRAILING", where=at_byte(pos))
    stored = layout.TRAILER.unpack_from(buf, body_end)[0]
    actual = zlib.crc32(memoryview(buf)[:body_end])
    if stored != actual:
        raise FormatError(f"CRC-32 mismatch (stored {stored:08x}, computed {actual:08x}): "
                          "the file is corrupt", code="HW-E-HWB-CRC", where=at_byte(body_end))
    _resolve_references(nodes, parents, ctx)
    return Scene(roots=roots)


def _resolve_references(nodes: list, parents: list[int], ctx: DecodeContext) -> None:
    for node, name, target in ctx.refs:
        setattr(node, name, nodes[target])
    for node, name, targets in ctx.ref_lists:
        setattr(node, name, [nodes[t] for t in targets])
    if ctx.refs or ctx.ref_lists:
        index = {id(n): i for i, n in enumerate(nodes)}
        cycle = instance_cycle(nodes, parents, index)
        if cycle:
            raise ValidationError(cycle[0], code="HW-E-REF-CYCLE", where=at_node(str(cycle[1])))


def read_file(path: Path, options=None, diag=None) -> Scene:
    """Registry reader (hwtool.formats)."""
    limits = getattr(options, "limits", None)
    data = read_input_bytes(path)
    try:
        return from_bytes(data, limits)
    except HwError as exc:
        raise exc.with_file(str(path))
