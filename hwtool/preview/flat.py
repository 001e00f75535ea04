"""Flat things in space as textured quads: Text objects and Movie frames (spec 7.11, 11.1).

Text is rasterized by FreeType through Pillow into an alpha mask (white, alpha =
glyph coverage) that modulates the Text's colour, so it is blended like any
transparent geometry and anti-aliased by the texture's bilinear filter.  Fonts:
the family name (or ``serif`` / ``sans-serif`` / ``monospace``) and style go to
fontconfig's ``fc-match`` when the machine has it; otherwise, or when it finds
nothing, Pillow's bundled FreeType font (Aileron) is used, so text renders on
any machine.  Layout follows the model's Text (shapes.py): local XY plane facing
+Z, baseline on the X axis, aligned at the origin, `height` = em height, lines
1.2 em apart downward.

A Movie frame is its image on a quad in the local XY plane facing +Z, centred on
the origin, one local unit per pixel (model operators.py).
"""

from __future__ import annotations

import functools
import shutil
import subprocess

import numpy as np

from .frame import Mesh, TextureImage

EM_PIXELS = 96  # glyph raster resolution per em
MAX_MASK_PIXELS = 8192  # per side of a text's mask: long texts get fewer pixels per em
MAX_TEXT_CHARS = 10_000  # a Text longer than this is drawn cut (with a warning by the caller)
LINE_SPACING = 1.2
_STYLE = {0: "", 1: ":bold", 2: ":italic", 3: ":bold:italic"}


@functools.lru_cache(maxsize=64)
def font_file(family: str, style: int) -> str | None:
    """Path of the font fontconfig picks for `family` in `style` (TextStyle value), or None."""
    if shutil.which("fc-match") is None:
        return None
    pattern = (family or "sans-serif").replace(":", " ") + _STYLE.get(int(style), "")
    try:
        done = subprocess.run(["fc-match", "-f", "%{file}", pattern], capture_output=True, text=True,
                              timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    path = done.stdout.strip()
    return path if done.returncode == 0 and path.lower().endswith((".ttf", ".otf", ".ttc")) else None


@functools.lru_cache(maxsize=64)
def load_font(family: str, style: int, size: int):
    from PIL import ImageFont

    path = font_file(family, style)
    if path:
        try:
            return ImageFont.truetype(path, size)
        except OSError:
            pass
    return ImageFont.load_default(size=size)


def quad(x0: float, y0: float, x1: float, y1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A rectangle in the local XY plane facing +Z: positions, triangles (CCW from +Z), texcoords."""
    positions = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    triangles = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
    texcoords = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    return positions, triangles, texcoords


def text_mask(text: str, family: str, style: int, align: int) -> tuple[np.ndarray, float, float, float]:
    """(mask (h, w, 4) float32, origin_x, origin_y, pixels per em): the text's image and where
    the local origin (first baseline, aligned) lies in it, in pixels from the top-left corner.

    The resolution is `EM_PIXELS` per em, less for texts whose mask would exceed
    `MAX_MASK_PIXELS` on a side (never below 8), so hostile text cannot blow up memory.
    """
    from PIL import Image, ImageDraw

    lines = text[:MAX_TEXT_CHARS].split("\n")
    em = EM_PIXELS
    font = load_font(family, int(style), em)
    longest = max(font.getlength(line) for line in lines)
    tallest = LINE_SPACING * em * len(lines)
    if max(longest, tallest) > MAX_MASK_PIXELS:
        em = max(8, int(em * MAX_MASK_PIXELS / max(longest, tallest)))
        font = load_font(family, int(style), em)
    ascent, descent = font.getmetrics()
    widths = [font.getlength(line) for line in lines]
    width = min(max(int(np.ceil(max(widths))) + 4, 1), MAX_MASK_PIXELS + 4)
    step = LINE_SPACING * em
    height = min(int(np.ceil(ascent + descent + step * (len(lines) - 1))) + 4, MAX_MASK_PIXELS + 4)
    image = Image.new("L", (width, height), 0)
    draw = ImageDraw.Draw(image)
    origin_x = {0: 2.0, 1: width / 2.0, 2: width - 2.0}.get(int(align), 2.0)
    for i, (line, w) in enumerate(zip(lines, widths)):
        x = {0: origin_x, 1: origin_x - w / 2.0, 2: origin_x - w}.get(int(align), origin_x)
        draw.text((x, 2 + ascent + i * step), line, fill=255, font=font, anchor="ls")
    alpha = np.asarray(image, dtype=np.float32) / 255.0
    mask = np.ones((height, width, 4), dtype=np.float32)
    mask[..., 3] = alpha
    return mask, origin_x, 2.0 + ascent, float(em)


def text_mesh(node, texture: int) -> tuple[Mesh, TextureImage] | None:
    """The Text node as a quad in its own frame (texture index `texture` for the mesh), or None."""
    if not node.text.strip():
        return None
    mask, ox, oy, em = text_mask(node.text, node.font_family, node.style, node.align)
    h, w = mask.shape[:2]
    s = float(node.height) / em
    positions, triangles, texcoords = quad(-ox * s, (oy - h) * s, (w - ox) * s, oy * s)
    mesh = Mesh(positions=positions, triangles=triangles, texcoords=texcoords,
                normals=np.tile([0.0, 0.0, 1.0], (4, 1)), color=tuple(node.color),
                opacity=float(node.opacity), texture=texture, name=node.name)
    return mesh, TextureImage(mask, wrap_s=1, wrap_t=1, filter=1)


def image_mesh(pixels: np.ndarray, texture: int, name: str = "") -> Mesh:
    """An image (h, w, 4) centred on the origin, one unit per pixel, unlit (a Movie frame)."""
    h, w = pixels.shape[:2]
    positions, triangles, texcoords = quad(-w / 2.0, -h / 2.0, w / 2.0, h / 2.0)
    return Mesh(positions=positions, triangles=triangles, texcoords=texcoords, texture=texture,
                lit=False, name=name)
