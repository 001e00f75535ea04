"""A Geom's decoded geometry in its parent's coordinates, ready for an exporter (spec 12.13.3).

The stream's positions live in the normalized cube; the Geom's Transform
(bounding-box centre and scale) maps them to the model coordinates of the
Geom's parent.  Normals turn with the rotation only and are renormalized here.
Decoding is cached per Geom so a mesh shared by many instances, or written
by several exporters of one run, is decoded once.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model import Geom


@dataclasses.dataclass
class MeshData:
    positions: np.ndarray              # (N, 3) float64, parent coordinates (vworld units)
    triangles: np.ndarray              # (T, 3) int64
    lines: np.ndarray                  # (L, 2) int64
    points: np.ndarray                 # (P,) int64
    normals: np.ndarray | None         # (N, 3) unit vectors
    colors: np.ndarray | None          # (N, 3 or 4) in 0..1
    texcoords: np.ndarray | None       # (N, 2); (0, 0) = image lower left (HoloWeb)


_CACHE: dict[int, tuple[Geom, MeshData]] = {}


def mesh_data(geom: Geom) -> MeshData:
    """Decode `geom` in its parent's coordinates (cached per Geom)."""
    from ..compress.geom import decode_geom

    hit = _CACHE.get(id(geom))
    if hit is not None and hit[0] is geom:
        return hit[1]
    decoded = decode_geom(geom)
    normals = decoded.normals
    if normals is not None:
        normals = np.asarray(normals, dtype=np.float64)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(length > 0, normals / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])
    colors = None if decoded.colors is None else np.clip(np.asarray(decoded.colors, np.float64), 0, 1)
    data = MeshData(np.asarray(decoded.positions, dtype=np.float64),
                    np.asarray(decoded.triangles, np.int64).reshape(-1, 3),
                    np.asarray(decoded.lines, np.int64).reshape(-1, 2),
                    np.asarray(decoded.points, np.int64).reshape(-1), normals, colors,
                    None if decoded.texcoords is None else np.asarray(decoded.texcoords, np.float64))
    if len(_CACHE) > 256:
        _CACHE.clear()
    _CACHE[id(geom)] = (geom, data)
    return data


def sampled_texcoords(data: MeshData, texture) -> np.ndarray | None:
    """The texture coordinates that are sampled: the stream's times the Texture's
    (scale_s, scale_t) (spec 9.1, hwtool's texture matrix); unscaled without a Texture."""
    if data.texcoords is None or texture is None:
        return data.texcoords
    return data.texcoords * np.array([texture.scale_s, texture.scale_t], dtype=np.float64)


def image_mime(data: bytes) -> str:
    """The MIME type of an image file from its magic bytes ('' when unknown)."""
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "image/png"
    if data[:3] == b"\xff\xd8\xff":
        return "image/jpeg"
    if data[:6] in (b"GIF87a", b"GIF89a"):
        return "image/gif"
    return ""


class ImageFiles:
    """Texture images written beside an exported file (OBJ, USD): one file per Texture.

    An embedded image gets a name from the output's stem and its type, once
    per Texture however many meshes use it; a referenced one keeps its URI.
    The files are written by the exporter, next to its own output.
    """

    def __init__(self, path, prefix: str = ""):
        self.path = path
        self.prefix = prefix  # e.g. "./" for USD asset paths
        self.names: dict[int, str] = {}
        self.files: list[tuple[object, bytes]] = []

    def name(self, tex) -> str:
        if id(tex) in self.names:
            return self.names[id(tex)]
        data = bytes(tex.image)
        if not data:
            self.names[id(tex)] = tex.uri
            return tex.uri
        ext = {"image/png": "png", "image/jpeg": "jpg", "image/gif": "gif"}.get(image_mime(data), "bin")
        name = f"{self.path.stem}_{len(self.names)}.{ext}"
        self.files.append((self.path.with_name(name), data))
        self.names[id(tex)] = f"{self.prefix}{name}"
        return self.names[id(tex)]


def as_png(data: bytes) -> bytes:
    """Re-encode an image the target format cannot carry (e.g. GIF) as PNG, deterministically.

    Pillow's decompression-bomb warning (an image past 89M pixels, which Pillow
    printed on stderr and then decoded) is an error here, like its bomb error."""
    import io
    import warnings

    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        with Image.open(io.BytesIO(data)) as image:
            out = io.BytesIO()
            image.convert("RGBA").save(out, format="PNG", optimize=False)
            return out.getvalue()
