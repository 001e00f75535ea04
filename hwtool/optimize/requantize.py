"""`hwtool convert IN.hwb -o OUT.hwb --position-bits 11`: compressed geometry quantized again.

A `.hwb`, `.hwt` or `.cg` input already holds compressed streams, which a conversion keeps
bit for bit.  When the user states coarser quantization than a stream has (CONTRACT.md:
"re-quantizing already-quantized data warns"), the stream is decoded and encoded again
(spec 12.13): positions, normals and colors at the stated bits where they are below the
stream's own, every other attribute at the stream's own bits (a table normal or a color on
its grid comes back as it was: a color is re-quantized from the value its stream encoded, not
from the decoded s.15 fraction), texture coordinates on their own grid.  Quantization
cannot add precision back, so finer bits than a stream's leave it as it is.

The stream is re-quantized in its own normalized coordinates (centre 0, scale 1: the
coarser grid is a subset of the finer one), so the Geom's Transform stays as it is, a
`.cg` (which has none) keeps its coordinates, and normals are not turned.  Vertices the
decoder repeats (a vertex sent twice) are welded first, so the mesh builder sees the mesh,
not the old stream's strips.  A Geom drawn through several Instances is one object,
re-encoded once.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Diagnostics
from ..model import BufferType, Geom, Scene, children_of
from ..options import ConvertOptions
from .simplify import weld
from .streambits import reencode_bits, stream_bits, stream_texcoord_bits

_PRIMITIVES = {BufferType.TRIANGLE: "triangles", BufferType.LINE: "lines", BufferType.POINT: "points"}


def requantize(scene: Scene, options: ConvertOptions, diag: Diagnostics) -> dict:
    """Re-encode every Geom whose stream is finer than `options.given_bits` ask (in place);
    warns once with what changed and returns the report's `requantized` stats."""
    asked = {name: getattr(options, name) for name in sorted(options.given_bits)}
    changed, kept = 0, 0
    before = after = 0
    seen: set[int] = set()
    stack = list(scene.roots)
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        stack.extend(children_of(node))
        if not isinstance(node, Geom) or not node.geometry.data:
            continue
        size = len(node.geometry.data)
        if _requantize_geom(node, options):
            changed += 1
            before += size
            after += len(node.geometry.data)
        else:
            kept += 1
    if changed:
        stated = ", ".join(f"{name.replace('_', ' ')} {bits}" for name, bits in sorted(asked.items()))
        diag.warn("HW-W-REQUANTIZE", f"compressed geometry quantized again ({stated}): {changed} Geom(s) "
                  f"decoded and re-encoded, {before} -> {after} bytes; the loss adds to the source's")
    return {"asked": asked, "geoms_reencoded": changed, "geoms_kept": kept,
            "stream_bytes_before": before, "stream_bytes_after": after}


def _requantize_geom(geom: Geom, options: ConvertOptions) -> bool:
    """Re-encode `geom` at the coarser of its own and the stated bits (`reencode_bits`);
    False (left as it is) when no stated bit count is below the stream's."""
    from ..compress.decoder import decode
    from ..compress.encoder import encode_mesh

    decoded = decode(geom.geometry)
    own = stream_bits(decoded)
    bits = reencode_bits(own, options)
    if bits == own:
        return False
    kind = _PRIMITIVES[geom.geometry.buffer_type]
    colors = decoded.colors
    if colors is not None:  # the values the encoder quantized (c * (2^bits - 1), rounded), not the s.15 ones
        shift = 15 - own["color_bits"]
        levels = (1 << own["color_bits"]) - 1
        colors = (decoded.colors_fixed[:, :colors.shape[1]].astype(np.int64) >> shift) / levels
    positions, primitives, normals, colors, texcoords = weld(
        decoded.positions, np.asarray(getattr(decoded, kind), dtype=np.int64), decoded.normals, colors,
        decoded.texcoords)
    arguments = {kind: primitives, "normals": normals, "colors": colors, "texcoords": texcoords,
                 "position_bits": bits["position_bits"], "normal_bits": bits.get("normal_bits", 6),
                 "color_bits": bits.get("color_bits", 8)}
    if texcoords is not None:
        arguments["texcoord_bits"] = stream_texcoord_bits(texcoords)
    geom.geometry = encode_mesh(positions, **arguments, center_scale=(np.zeros(3), 1.0)).geometry
    return True
