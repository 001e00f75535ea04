"""The background behind everything: Sky colour, BackgroundRamp, BackgroundTexture (spec 8.5, 8.3).

The ramp and the sphere mapping look up each sample's view ray in the viewer
root's frame: elevation -90 degrees (straight down) is ramp t = 0 and image
row bottom, +90 is t = 1 and the top row; azimuth runs from -Z (u = 0.5, the
view of an unrotated camera) around through +X.  A texture's alpha lets the
colour behind it show through.  The screen mapping stretches the image over
the window.
"""

from __future__ import annotations

import numpy as np

from .camera import Camera
from .frame import Environment


def _rays(camera: Camera, width: int, height: int, k: int) -> np.ndarray:
    """(H*k, W*k, 3) unit view rays of the sample centres, world axes."""
    fx, fy = camera.focal(width, height)
    sw, sh = width * k, height * k
    nx = (np.arange(sw) + 0.5) / sw * 2.0 - 1.0
    ny = 1.0 - (np.arange(sh) + 0.5) / sh * 2.0
    ex, ey = np.meshgrid(nx / fx, ny / fy)
    eye_rays = np.stack([ex, ey, -np.ones_like(ex)], axis=-1)
    rays = eye_rays @ camera.basis().T
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def _sample(pixels: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    h, w = pixels.shape[:2]
    x = np.clip((u * w).astype(np.int64), 0, w - 1)
    y = np.clip(((1.0 - v) * h).astype(np.int64), 0, h - 1)
    return pixels[y, x]


def background(env: Environment, camera: Camera, width: int, height: int, k: int) -> np.ndarray | None:
    """(H*k, W*k, 3) float32 background picture, or None for a plain Sky colour."""
    if env.background_ramp is None and env.background_texture is None:
        return None
    sw, sh = width * k, height * k
    image = np.empty((sh, sw, 3), dtype=np.float32)
    image[:] = np.asarray(env.background, dtype=np.float32)
    rays = None
    if env.background_ramp is not None:
        rays = _rays(camera, width, height, k)
        t = (np.arcsin(np.clip(rays[..., 1], -1.0, 1.0)) / np.pi) + 0.5
        ramp = np.asarray(env.background_ramp, dtype=np.float64)
        for c in range(3):
            image[..., c] = np.interp(t, ramp[:, 0], ramp[:, 1 + c])
    if env.background_texture is not None:
        texture, mapping = env.background_texture
        if mapping == 1:  # SCREEN
            u, v = np.meshgrid((np.arange(sw) + 0.5) / sw, 1.0 - (np.arange(sh) + 0.5) / sh)
        else:
            rays = _rays(camera, width, height, k) if rays is None else rays
            u = (np.arctan2(rays[..., 0], -rays[..., 2]) / (2 * np.pi)) % 1.0
            u = (u + 0.5) % 1.0
            v = np.arcsin(np.clip(rays[..., 1], -1.0, 1.0)) / np.pi + 0.5
        texel = _sample(texture.pixels, u, v)
        alpha = texel[..., 3:4]
        image = (texel[..., :3] * alpha + image * (1.0 - alpha)).astype(np.float32)
    return image
