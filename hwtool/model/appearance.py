"""Texture and Material, what Geom's texture and material indices point at (spec 6.4.3, 9.1).

Both are leaves with an `index` (1-255) by which Geoms, Texts and
BackgroundTextures refer to them: the node with that index among the
children of the nearest enclosing group that has one (see `Geom`).  Their
Transform is unused except to locate them (spec 3.1: all objects have one).
"""

from __future__ import annotations

import dataclasses

from .enums import TextureFilter, TextureWrap
from .fields import CType, component
from .node import Located


@dataclasses.dataclass(eq=False, repr=False)
class Texture(Located):
    """A texture map (spec 9.1; no table in the spec).

    hwtool's decisions: the image is either embedded (`image`: a complete
    PNG or JPEG file) or referenced (`uri`, relative to the file's folder);
    exactly one of them is given.  Texture coordinates come from the
    geometry stream (tex mode); (0, 0) is the image's lower left corner.
    The texture color multiplies the lit base color (OpenGL MODULATE).
    Stream texture coordinates are multiplied by (`scale_s`, `scale_t`)
    before sampling (a scaling texture matrix, as OpenGL's, spec 13): the
    stream holds only [-1, 1) (spec 12.13.5), so coordinates that span more
    are stored divided by a power of two and this scale restores them.
    """

    KIND = "Texture"
    KIND_ID = 80

    index: int = component(CType.U8, 1, spec="(texture index)")
    uri: str = component(CType.STR, "", spec="(image URI)")
    image: bytes = component(CType.BYTES, b"", spec="(embedded image file)")
    wrap_s: TextureWrap = component(CType.ENUM, TextureWrap.REPEAT, enum=TextureWrap, spec="(wrap u)")
    wrap_t: TextureWrap = component(CType.ENUM, TextureWrap.REPEAT, enum=TextureWrap, spec="(wrap v)")
    filter: TextureFilter = component(CType.ENUM, TextureFilter.MIPMAP, enum=TextureFilter, spec="(filter)")
    scale_s: float = component(CType.F32, 1.0, spec="(texture coordinate scale u)")
    scale_t: float = component(CType.F32, 1.0, spec="(texture coordinate scale v)")


@dataclasses.dataclass(eq=False, repr=False)
class Material(Located):
    """OpenGL-style surface reflectance ("the usual suspect", spec 9.1; no table in the spec).

    hwtool's decisions: the Geom's color (or per-vertex color) is the
    surface color; it is multiplied by `diffuse` and `ambient` for those
    lighting terms, while `specular` and `emissive` are used as they are
    and `shininess` is the OpenGL specular exponent (0 .. 128).  The default
    material of index 0 is ambient = diffuse = 1, specular = emissive = 0.
    Zeroing all but emissive gives unlit geometry (spec 11.1).
    """

    KIND = "Material"
    KIND_ID = 81

    index: int = component(CType.U8, 1, spec="(material index)")
    ambient: tuple[float, float, float] = component(CType.COLOR3F, (1.0, 1.0, 1.0), spec="(ambient)")
    diffuse: tuple[float, float, float] = component(CType.COLOR3F, (1.0, 1.0, 1.0), spec="(diffuse)")
    specular: tuple[float, float, float] = component(CType.COLOR3F, (0.0, 0.0, 0.0), spec="(specular)")
    emissive: tuple[float, float, float] = component(CType.COLOR3F, (0.0, 0.0, 0.0), spec="(emissive)")
    shininess: float = component(CType.F32, 0.0, spec="(shininess)")
