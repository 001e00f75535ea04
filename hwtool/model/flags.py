"""Annotation flags (spec 3.1, 6.2, 6.3, 6.4, 6.4.3, 7.2).

One `IntFlag` for every annotation the spec names, each with a fixed bit that
never changes (it is the `.hwb` encoding and the `.hwt` spelling).  Which
flags make sense on which kind of node is checked by validation, not here.
"""

from __future__ import annotations

from enum import IntFlag


class Flags(IntFlag):
    NONE = 0
    # 6.2 transform annotations
    CONSTANT_TRANSFORM = 1 << 0
    STATIC_TRANSFORM = 1 << 1
    DYNAMIC_TRANSFORM = 1 << 2
    # 6.3 read/write disabling of the whole node (and below)
    WRITE_DISABLED = 1 << 3
    READ_DISABLED = 1 << 4
    # 6.4 group annotations
    UNION_CONST = 1 << 5
    CULL_SEP = 1 << 6
    DB_ORG = 1 << 7
    ELE_ANI_PRESENT = 1 << 8
    ELE_ANI_XFORM = 1 << 9
    ELE_ANI_ATTR = 1 << 10
    INSTANCE = 1 << 11
    # 6.4.3 geometry field disabling
    GEOM_WRITE_DISABLED = 1 << 12
    GEOM_READ_DISABLED = 1 << 13
    # 7.2 elemental animation operator spline disabling
    SPLINE_WRITE_DISABLED = 1 << 14
    SPLINE_READ_DISABLED = 1 << 15
