"""Pictures compared: PSNR, a difference heat map, side-by-side sheets (the visual half of `hwtool diff`)."""

from __future__ import annotations

import numpy as np

PSNR_CAP = 100.0  # identical pictures report this instead of infinity (JSON has no inf)
HEAT_FULL_SCALE = 64.0  # grey levels of difference that reach the top of the heat ramp

# black -> purple -> red -> yellow -> white
_RAMP = np.array([[0, 0, 0], [90, 20, 140], [200, 40, 60], [250, 180, 30], [255, 255, 255]], dtype=np.float64)


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """Peak signal-to-noise ratio in dB of two uint8 pictures of one size (capped at PSNR_CAP)."""
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    if mse == 0.0:
        return PSNR_CAP
    return min(PSNR_CAP, 10.0 * np.log10(255.0 ** 2 / mse))


def heat_map(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: the largest channel difference per pixel on a black-to-white heat ramp."""
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2).astype(np.float64)
    t = np.clip(diff / HEAT_FULL_SCALE, 0.0, 1.0) * (len(_RAMP) - 1)
    i = np.minimum(t.astype(np.int64), len(_RAMP) - 2)
    f = (t - i)[..., None]
    return np.clip(_RAMP[i] * (1 - f) + _RAMP[i + 1] * f + 0.5, 0, 255).astype(np.uint8)


def sheet(rows: list[list[np.ndarray]], gap: int = 4, background: int = 32) -> np.ndarray:
    """Pictures of one size laid out in rows with a gap between them."""
    h, w = rows[0][0].shape[:2]
    cols = max(len(r) for r in rows)
    out = np.full((len(rows) * h + (len(rows) - 1) * gap, cols * w + (cols - 1) * gap, 3), background,
                  dtype=np.uint8)
    for r, row in enumerate(rows):
        for c, image in enumerate(row):
            y, x = r * (h + gap), c * (w + gap)
            out[y:y + h, x:x + w] = image
    return out
