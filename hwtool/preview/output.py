"""Writing pictures: PNG, numbered PNG sequences and animated PNG, always atomically (CONTRACT.md)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..atomic import write_bytes


def png_bytes(image: np.ndarray) -> bytes:
    """A PNG file of an (H, W, 3) uint8 image (deterministic: no timestamps or text chunks)."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8), "RGB").save(buffer, format="PNG",
                                                                             optimize=False)
    return buffer.getvalue()


def write_png(path: str | Path, image: np.ndarray) -> None:
    write_bytes(path, png_bytes(image))


def apng_bytes(images: list[np.ndarray], frame_ms: float) -> bytes:
    """An animated PNG looping forever, `frame_ms` per frame."""
    from PIL import Image

    frames = [Image.fromarray(np.ascontiguousarray(i, dtype=np.uint8), "RGB") for i in images]
    buffer = io.BytesIO()
    frames[0].save(buffer, format="PNG", save_all=True, append_images=frames[1:],
                   duration=max(int(round(frame_ms)), 1), loop=0, default_image=False)
    return buffer.getvalue()


def sequence_path(output: str | Path, index: int, count: int) -> Path:
    """The path of frame `index`: a printf pattern (``frame_%04d.png``) or ``out_0003.png``."""
    text = str(output)
    if "%" in text:
        return Path(text % index)
    path = Path(text)
    width = max(4, len(str(count - 1)))
    return path.with_name(f"{path.stem}_{index:0{width}d}{path.suffix or '.png'}")
