"""Displayed leaf kinds: Geom, Text, and Collision, its invisible stand-in (spec 6.4.3, 9.1, 11.1)."""

from __future__ import annotations

import dataclasses

from .enums import TextAlign, TextStyle
from .fields import CType, component
from .geometry import CompressedGeometry
from .node import Located


@dataclasses.dataclass(eq=False, repr=False)
class Geom(Located):
    """Points, lines or triangles as compressed geometry (Table 6-3).

    The Transform holds the denormalizing transform of the stream (bounding
    box centre and scale, spec 12.13.3).  `color` and `opacity` are the base
    color; per-vertex colors in the stream replace `color`.

    Material and texture indices (hwtool's decision; the spec calls them
    "indirect pointers"): index 0 means *none* (the default material: white,
    lit; untextured).  An index k >= 1 names the Material (Texture) node with
    ``index == k`` that is a child of the nearest enclosing group having one
    -- searching from the Geom's parent up to its HRoot, like lexical scope, so
    an imported file puts its Materials and Textures under its HRoot.
    Validation reports an index that does not resolve.
    """

    KIND = "Geom"
    KIND_ID = 5

    color: tuple[float, float, float] = component(CType.COLOR3F, (1.0, 1.0, 1.0), spec="Color")
    opacity: float = component(CType.F32, 1.0, spec="Opacity")
    material_index: int = component(CType.U8, 0, spec="MaterialIndex")
    texture_index: int = component(CType.U8, 0, spec="TextureIndex")
    geometry: CompressedGeometry = component(CType.GEOMETRY, factory=CompressedGeometry, spec="Geometry")


@dataclasses.dataclass(eq=False, repr=False)
class Text(Located):
    """A line of Unicode text drawn as flat geometry (spec 2.3, 11.1; no table in the spec).

    hwtool's decisions: the text lies in the local XY plane facing +Z, the
    baseline on the X axis, aligned at the origin by `align`; `height` is the
    em height in local units; `font_family` is a family name or one of
    ``serif``, ``sans-serif``, ``monospace`` (a browser substitutes what it
    has).  Color, opacity and material index work as for Geom.  Multiple lines
    are separated by ``\\n`` and advance by 1.2 x height downward.
    """

    KIND = "Text"
    KIND_ID = 6

    text: str = component(CType.STR, "", spec="(Unicode text)")
    font_family: str = component(CType.STR, "sans-serif", spec="(font family)")
    style: TextStyle = component(CType.ENUM, TextStyle.PLAIN, enum=TextStyle, spec="(font style)")
    align: TextAlign = component(CType.ENUM, TextAlign.LEFT, enum=TextAlign, spec="(alignment)")
    height: float = component(CType.F32, 1.0, spec="(em height)")
    color: tuple[float, float, float] = component(CType.COLOR3F, (1.0, 1.0, 1.0), spec="Color")
    opacity: float = component(CType.F32, 1.0, spec="Opacity")
    material_index: int = component(CType.U8, 0, spec="MaterialIndex")


@dataclasses.dataclass(eq=False, repr=False)
class Collision(Located):
    """A low polygon count stunt double for collision detection (spec 9.1).

    hwtool's decisions: a Collision node is never drawn; its (compressed,
    triangle) geometry, placed by its Transform like a Geom's, stands in for
    all the *other* children of its parent group in collision tests.  A group
    without one collides with its rendered geometry.
    """

    KIND = "Collision"
    KIND_ID = 82

    geometry: CompressedGeometry = component(CType.GEOMETRY, factory=CompressedGeometry, spec="(geometry)")
