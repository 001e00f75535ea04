"""Write a Scene as `.hwb` bytes (docs/hwb-format.md; spec 6.1, 14.3).

Deterministic by construction: nodes in pre-order, components in declaration
order, no timestamps, no dict or set iteration in what reaches the bytes, so
the same Scene gives the same bytes in every process (CONTRACT.md).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

from ..errors import HwError, ValidationError, at_node
from ..model.scene import Scene
from . import layout
from .codec import codec_for, describe_encode_error
from .structure import (UnknownNode, check_references, check_unknown, gc_paused, has_children, node_label,
                        preorder)

_ENCODE_ERRORS = (struct.error, TypeError, ValueError, OverflowError, AttributeError, KeyError,
                  IndexError)


def to_bytes(scene: Scene) -> bytes:
    """The `.hwb` bytes of a scene.  Raises ValidationError for what cannot be written
    (values out of range, NaN, references outside the scene, cycles)."""
    with gc_paused():
        return _encode(scene)


def _encode(scene: Scene) -> bytes:
    order = preorder(scene)
    index = check_references(order)
    if len(order) > 0xFFFFFFFF - 1:
        raise ValidationError("too many nodes for .hwb", code="HW-E-HWB-TOO-MANY")
    parts = [layout.HEADER.pack(layout.MAGIC, layout.VERSION_MAJOR, layout.VERSION_MINOR,
                                len(order), len(scene.roots))]
    append = parts.append
    record = layout.RECORD.pack
    codecs: dict[type, object] = {}
    for i, (node, _) in enumerate(order):
        cls = type(node)
        if cls is UnknownNode:
            check_unknown(node, str(i))
            payload = bytes(node.payload)
            kind_id = node.kind_id
        else:
            codec = codecs.get(cls)
            if codec is None:
                codec = codecs[cls] = _codec_of(cls, i)
            try:
                payload = codec.encode(node, index)
            except _ENCODE_ERRORS as exc:
                raise ValidationError(f"{node_label(node)}: {describe_encode_error(node, exc)}",
                                      code="HW-E-HWB-VALUE", where=at_node(str(i))) from exc
            kind_id = cls.KIND_ID
        kids = (node.children or ()) if has_children(cls) else ()
        try:
            append(record(kind_id, len(kids), len(payload)))
        except struct.error as exc:
            raise ValidationError(f"{node_label(node)}: record does not fit .hwb ({exc})",
                                  code="HW-E-HWB-VALUE", where=at_node(str(i))) from exc
        append(payload)
    crc = 0
    for part in parts:          # the CRC part by part, so the file is joined once (10 MB baked)
        crc = zlib.crc32(part, crc)
    append(layout.TRAILER.pack(crc))
    return b"".join(parts)


def _codec_of(cls: type, i: int):
    from ..model.node import KINDS_BY_ID
    if KINDS_BY_ID.get(getattr(cls, "KIND_ID", None)) is not cls:
        raise ValidationError(f"{cls.__name__} is not a registered node kind",
                              code="HW-E-HWB-KIND", where=at_node(str(i)))
    return codec_for(cls)


def write_file(scene: Scene, path: Path, options=None, diag=None) -> dict:
    """Registry writer (hwtool.formats): write atomically, ``-`` = stdout."""
    from ..atomic import write_bytes
    data = to_bytes(scene)
    try:
        write_bytes(path, data)
    except HwError as exc:
        raise exc.with_file(str(path))
    return {"bytes": len(data)}
