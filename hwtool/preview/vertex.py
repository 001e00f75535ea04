"""The vertex stage as numba kernels: affine transforms, eye/clip coordinates, clip outcodes.

These are the per-vertex loops of the pipeline.  They are kernels rather than
numpy expressions because ``(N, 3) @ (3, k)`` goes through BLAS, whose threads
fight numba's (and anyone else's) on a busy 2-core machine -- measured at
0.5-0.8 s for 500,000 vertices against a few milliseconds here.  Small inputs
run the serial compilation (`kernels.py`).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .kernels import kernel_pair, pick


def _affine(points, m, t, out):
    for i in prange(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        for r in range(3):
            out[i, r] = m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + t[r]


_AFFINE = kernel_pair(_affine)


def affine(points: np.ndarray, matrix: np.ndarray, translation=None) -> np.ndarray:
    """points @ matrix.T + translation, float64 (N, 3)."""
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    t = np.zeros(3) if translation is None else np.asarray(translation, dtype=np.float64)
    out = np.empty_like(points)
    pick(_AFFINE, len(points))(points, np.ascontiguousarray(matrix, dtype=np.float64), t, out)
    return out


def _eye_and_clip(points, eye, basis, fx, fy, rel, clip):
    for i in prange(points.shape[0]):
        x = points[i, 0] - eye[0]
        y = points[i, 1] - eye[1]
        z = points[i, 2] - eye[2]
        rel[i, 0], rel[i, 1], rel[i, 2] = x, y, z
        ex = basis[0, 0] * x + basis[1, 0] * y + basis[2, 0] * z
        ey = basis[0, 1] * x + basis[1, 1] * y + basis[2, 1] * z
        ez = basis[0, 2] * x + basis[1, 2] * y + basis[2, 2] * z
        clip[i, 0] = fx * ex
        clip[i, 1] = fy * ey
        clip[i, 2] = -ez


_EYE_AND_CLIP = kernel_pair(_eye_and_clip)


def eye_and_clip(points, eye, basis, fx: float, fy: float) -> tuple[np.ndarray, np.ndarray]:
    """(positions relative to the eye in world axes, clip coordinates (x, y, w)) of world points."""
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    rel = np.empty_like(points)
    clip = np.empty_like(points)
    kernel = pick(_EYE_AND_CLIP, len(points))
    kernel(points, np.asarray(eye, dtype=np.float64), np.ascontiguousarray(basis, dtype=np.float64),
           float(fx), float(fy), rel, clip)
    return rel, clip


def _outcodes(clip, planes, out):
    for i in prange(clip.shape[0]):
        code = 0
        for p in range(planes.shape[0]):
            d = planes[p, 0] * clip[i, 0] + planes[p, 1] * clip[i, 1] + planes[p, 2] * clip[i, 2] + planes[p, 3]
            if d < 0:
                code |= 1 << p
        out[i] = code


_OUTCODES = kernel_pair(_outcodes)


def outcodes(clip: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """Bit p set where a vertex is outside plane p (planes as in `clip.clip_planes`)."""
    out = np.empty(clip.shape[0], dtype=np.int32)
    pick(_OUTCODES, clip.shape[0])(np.ascontiguousarray(clip, dtype=np.float64),
                                   np.ascontiguousarray(planes, dtype=np.float64), out)
    return out


def _classify(tris, codes, out):
    for t in prange(tris.shape[0]):
        a, b, c = codes[tris[t, 0]], codes[tris[t, 1]], codes[tris[t, 2]]
        if a & b & c:
            out[t] = 2  # wholly outside one plane
        elif a | b | c:
            out[t] = 1  # crosses a plane
        else:
            out[t] = 0


_CLASSIFY = kernel_pair(_classify)


def classify(tris: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """Per triangle: 0 inside, 1 to be cut, 2 dropped."""
    out = np.empty(tris.shape[0], dtype=np.int8)
    pick(_CLASSIFY, tris.shape[0])(np.ascontiguousarray(tris, dtype=np.int32), codes, out)
    return out


def _to_screen(clip, width, height, near, far, x, y, z, iw):
    for i in prange(clip.shape[0]):
        w = clip[i, 2]
        inv = 1.0 / w if w > 0 else 1.0  # vertices behind the eye are no longer referenced after clipping
        x[i] = (clip[i, 0] * inv * 0.5 + 0.5) * width
        y[i] = (0.5 - clip[i, 1] * inv * 0.5) * height
        z[i] = far / (far - near) * (1.0 - near * inv)
        iw[i] = inv


_TO_SCREEN = kernel_pair(_to_screen)


def to_screen(clip: np.ndarray, width: int, height: int, near: float, far: float):
    """(x, y, window depth, 1/w) in sample pixels of clip-space vertices (GL's depth range 0..1)."""
    n = clip.shape[0]
    x, y, z, iw = (np.empty(n) for _ in range(4))
    kernel = pick(_TO_SCREEN, n)
    kernel(np.ascontiguousarray(clip, dtype=np.float64), float(width), float(height), float(near), float(far),
           x, y, z, iw)
    return x, y, z, iw
