"""Files a world refers to: texture images and linked worlds (spec 8.9, 9.1; CONTRACT.md).

References resolve against the referring file's folder and only inside the
*input's* folder (the top-level file's), unless ``options.allow_external``;
there is no network access ever (a URI with a scheme is refused).  Decoded
textures and loaded link targets are cached per evaluation run, so an
animation or a turntable decodes each once.
"""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import HwError
from ..options import ConvertOptions
from .frame import TextureImage

_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


class Resources:
    def __init__(self, root_dir: Path | None, options: ConvertOptions, diag: Diagnostics):
        self.root_dir = root_dir.resolve() if root_dir is not None else None
        self.options = options
        self.diag = diag
        self._textures: dict[int, TextureImage | None] = {}
        self._scenes: dict[Path, object] = {}

    def resolve(self, uri: str, base_dir: Path | None, where: str) -> Path | None:
        """The local file `uri` names, or None (with a warning) when it may not or cannot be used."""
        if not uri:
            self.diag.warn("HW-W-REF-EMPTY", "empty file reference", where)
            return None
        if _SCHEME.match(uri) and not re.match(r"^[A-Za-z]:[\\/]", uri):
            if uri.startswith("file:"):
                uri = uri[5:].lstrip("/") if not uri.startswith("file:///") else uri[7:]
            else:
                self.diag.warn("HW-W-REF-NETWORK", f"'{uri}' is a network reference; hwtool never fetches", where)
                return None
        if base_dir is None:
            self.diag.warn("HW-W-REF-NO-BASE", f"'{uri}' cannot be resolved: the scene has no folder", where)
            return None
        target = (base_dir / uri).resolve()
        if not self.options.allow_external and self.root_dir is not None \
                and not target.is_relative_to(self.root_dir):
            self.diag.warn("HW-W-REF-OUTSIDE", f"'{uri}' resolves outside the input's folder "
                           "(use --allow-external)", where)
            return None
        if not target.is_file():
            self.diag.warn("HW-W-REF-MISSING", f"'{uri}' does not exist", where)
            return None
        return target

    def texture(self, node, base_dir: Path | None, where: str) -> TextureImage | None:
        """The decoded image of a Texture node (embedded bytes, else its uri), cached."""
        key = id(node)
        if key not in self._textures:
            self._textures[key] = self._decode_texture(node, base_dir, where)
        return self._textures[key]

    def _decode_texture(self, node, base_dir, where) -> TextureImage | None:
        data = node.image
        if not data and node.uri:
            path = self.resolve(node.uri, base_dir, where)
            if path is None:
                return None
            data = path.read_bytes()
        if not data:
            self.diag.warn("HW-W-TEXTURE-EMPTY", "texture has no image", where)
            return None
        pixels = decode_image(data)
        if pixels is None:
            self.diag.warn("HW-W-TEXTURE-DECODE", "texture image could not be decoded", where)
            return None
        return TextureImage(pixels, int(node.wrap_s), int(node.wrap_t), int(node.filter))

    def linked_scene(self, path: Path, where: str):
        """The Scene of a link target (read with hwtool.api.read_scene), cached; None on error."""
        if path not in self._scenes:
            from ..api import read_scene
            try:
                self._scenes[path] = read_scene(path, self.options, self.diag)
            except HwError as exc:
                self.diag.warn("HW-W-LINK-READ", f"linked file not loaded: {exc}", where)
                self._scenes[path] = None
        return self._scenes[path]


MAX_TEXTURE_SIDE = 4096  # larger images are scaled down for the preview (memory: 16 bytes a texel)


def decode_image(data: bytes) -> np.ndarray | None:
    """(h, w, 4) float32 rgba in [0, 1] of a PNG/JPEG/GIF file's bytes (first frame), or None.

    Pillow's decompression-bomb check applies, its warning (past 89M pixels, printed
    on stderr before) as an error; images larger than `MAX_TEXTURE_SIDE` on a side are
    scaled down (a preview needs no more).
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as image:
                rgba = image.convert("RGBA")
                if max(rgba.size) > MAX_TEXTURE_SIDE:
                    rgba.thumbnail((MAX_TEXTURE_SIDE, MAX_TEXTURE_SIDE), Image.Resampling.BILINEAR)
                return np.asarray(rgba, dtype=np.float32) / 255.0
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError,
            Image.DecompressionBombWarning):
        return None
