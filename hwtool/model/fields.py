"""Component types of HoloWeb objects and the field declarations built on them.

Spec 6.1: every object is a sequence of components whose *types* (double vs
single precision, 8-bit index, enum, reference, ...) are fixed by its table.
Each node class declares its components as dataclass fields made with
`component()`, carrying a `CType`; the `.hwb` and `.hwt` serializers walk
``fields_of(cls)`` in declaration order, so adding an object kind needs no
serializer code.  Declaration order is the spec table's order.
"""

from __future__ import annotations

import dataclasses
from enum import Enum
from typing import Any, Callable


class CType(str, Enum):
    """How a component is stored.  The value is the name used in docs."""

    U8 = "u8"            # 8-bit unsigned (material / texture index, light number)
    U16 = "u16"
    U32 = "u32"
    I32 = "i32"          # "an integer value"
    F32 = "f32"          # single precision
    F64 = "f64"          # double precision
    BOOL = "bool"
    STR = "str"          # Unicode text (names, URIs, Java source)
    BYTES = "bytes"      # opaque bytes (image files, byte code, audio)
    VEC3D = "vec3d"      # 3 x f64
    VEC3F = "vec3f"      # 3 x f32
    COLOR3F = "color3f"  # RGB, 3 x f32
    QUAT4F = "quat4f"    # [qx qy qz qw], 4 x f32
    GEN_ORI = "gen_ori"  # spec 4.2: translation 3 x f64, quaternion 4 x f32, scale f64
    UCOORD = "ucoord"    # spec 4.1: three signed 256-bit fixed-point integers
    ENUM = "enum"        # an `enum` member; stored as u8 of its value
    FLAGS = "flags"      # annotation flags (`IntFlag`), stored as u32
    REF = "ref"          # reference to another node (or None)
    REFS = "refs"        # list of references
    RECORDS = "records"  # array of fixed-layout records, see `Component.layout`
    BYTES_LIST = "bytes_list"  # list of opaque byte strings (movie frames, ...)
    F64_LIST = "f64_list"
    GEOMETRY = "geometry"  # compressed geometry (model.geometry.CompressedGeometry)
    CHILDREN = "children"  # the child nodes of a group kind


@dataclasses.dataclass(frozen=True)
class Component:
    """Metadata of one declared component.

    `layout` (RECORDS only) is a string of struct codes, one per column, e.g.
    ``"dddd"`` for PPath's (alpha, x, y, z) or ``"dffff"`` for RPath's
    (alpha, qx, qy, qz, qw); values are then a tuple of tuples of floats.
    `enum` is the Enum class of ENUM and FLAGS components.
    `spec` names the table row it implements (for docs and error messages).
    """

    ctype: CType
    layout: str | None = None
    enum: type | None = None
    spec: str = ""


def component(ctype: CType, default: Any = dataclasses.MISSING, *,
              factory: Callable[[], Any] | None = None, layout: str | None = None,
              enum: type | None = None, spec: str = "") -> Any:
    """Declare a dataclass field as a HoloWeb component of type `ctype`."""
    meta = {"hw": Component(ctype, layout, enum, spec)}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def fields_of(cls_or_node: Any) -> tuple[tuple[str, Component], ...]:
    """The (name, Component) pairs of a node class, in declaration order (cached)."""
    cls = cls_or_node if isinstance(cls_or_node, type) else type(cls_or_node)
    cached = cls.__dict__.get("_hw_fields")
    if cached is None:
        cached = tuple((f.name, f.metadata["hw"]) for f in dataclasses.fields(cls)
                       if "hw" in f.metadata)
        setattr(cls, "_hw_fields", cached)
    return cached
