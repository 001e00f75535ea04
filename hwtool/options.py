"""Options shared by readers, writers and commands, with their documented defaults.

One options object travels through a conversion (glTF-Transform style); each
reader or writer uses the fields that concern it.  Defaults are chosen so the
visible error stays below what a viewer notices; the report prints the values
actually used.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class Limits:
    """Global caps against hostile input (CONTRACT.md, "Hostile and broken input")."""

    max_nodes: int = 10_000_000
    max_depth: int = 10_000
    max_string_bytes: int = 16 * 1024 * 1024
    max_vertices: int = 100_000_000
    max_link_depth: int = 16


@dataclasses.dataclass
class ConvertOptions:
    # geometry quantization (spec 12.5-12.7)
    position_bits: int = 16
    normal_bits: int = 6
    color_bits: int = 8
    # the quantization options the user stated (names of the fields above): an input that is
    # already compressed (.hwb, .hwt, .cg) is re-encoded where these are coarser than its
    # streams (hwtool.optimize.requantize); the defaults never re-quantize it
    given_bits: frozenset[str] = frozenset()
    # references outside the input's folder (textures, .mtl, USD layers, links)
    allow_external: bool = False
    # animation import
    animation: str | None = None  # clip name or index; default the first
    loop: bool = True
    bake_fps: float = 30.0
    bake: bool = True
    # LOD chains: fractions of triangles kept per level, or a target error
    lod: tuple[float, ...] | None = None
    lod_error: float | None = None
    # OBJ has no units: metres per OBJ unit (1.0 = metres, like glTF; 0.01 for centimetre files)
    obj_meters_per_unit: float = 1.0
    limits: Limits = dataclasses.field(default_factory=Limits)
