"""Per-vertex lighting and depth cueing, as OpenGL 1.x fixed function does it (spec 8.4, 8.6, 13.1).

The spec's render chapter (13.1) only says "the usual"; HoloWeb's lights are
GL's eight numbered lights, so the lighting equation is GL's (Gouraud: lit per
vertex, colours interpolated), with a local viewer:

    colour = emissive + global_ambient * Ka
           + sum_i att_i * spot_i * (ambient_i * Ka + max(N.L, 0) * C_i * Kd
                                     + [N.L > 0] * max(N.H, 0)^shininess * C_i * Ks)

Ka and Kd are the geometry's colour (vertex colours, else the Geom colour)
times the material's factors (GL_COLOR_MATERIAL); an ``ambient`` light adds
C_i * Ka only.  att = 1 / (c + l d + q d^2) for local and spot lights; spot =
max(-L.D, 0)^exponent inside the cone (half-angle `spot_cutoff`), 0 outside.
Lighting is one-sided, as GL's default: a surface seen from behind its normal
gets only the ambient and emissive terms.
"""

from __future__ import annotations

import numpy as np

from .frame import DepthCue, LightSource, Surface


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def vertex_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh (for geometry that has none)."""
    p = positions[triangles]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    idx = triangles.reshape(-1)
    out = np.empty_like(positions)
    n = positions.shape[0]
    for axis in range(3):
        out[:, axis] = np.bincount(idx, weights=np.repeat(face[:, axis], 3), minlength=n)
    return _unit(out)


def light_vertices(positions: np.ndarray, normals: np.ndarray, color: np.ndarray,
                   surface: Surface, lights: list[LightSource],
                   global_ambient) -> np.ndarray:
    """(N, 3) lit colours.  positions are relative to the eye (world axes), lights too."""
    n = _unit(np.asarray(normals, dtype=np.float64))
    ka = color * np.asarray(surface.ambient, dtype=np.float64)
    kd = color * np.asarray(surface.diffuse, dtype=np.float64)
    ks = np.asarray(surface.specular, dtype=np.float64)
    out = np.asarray(surface.emissive, dtype=np.float64) + ka * np.asarray(global_ambient, dtype=np.float64)
    view = _unit(-positions)
    for light in lights:
        c = np.asarray(light.color, dtype=np.float64)
        if light.kind == "ambient":
            out = out + ka * c
            continue
        if light.kind == "directional":
            to_light = np.broadcast_to(_unit(-np.asarray(light.direction, dtype=np.float64)), positions.shape)
            factor = 1.0
        else:
            delta = np.asarray(light.position, dtype=np.float64) - positions
            d = np.linalg.norm(delta, axis=1)
            to_light = delta / np.where(d > 0, d, 1.0)[:, None]
            k0, k1, k2 = light.attenuation
            factor = 1.0 / np.maximum(k0 + k1 * d + k2 * d * d, 1e-12)
            if light.kind == "spot":
                axis = _unit(np.asarray(light.direction, dtype=np.float64))
                cos_angle = -(to_light @ axis)
                inside = cos_angle >= np.cos(light.spot_cutoff)
                factor = factor * np.where(inside, np.maximum(cos_angle, 0.0) ** light.spot_exponent, 0.0)
        ndotl = np.einsum("ij,ij->i", n, to_light)
        lambert = np.maximum(ndotl, 0.0)
        half = _unit(to_light + view)
        ndoth = np.maximum(np.einsum("ij,ij->i", n, half), 0.0)
        if surface.shininess > 0:
            spec = np.where(ndotl > 0, ndoth ** surface.shininess, 0.0)
        else:
            spec = (ndotl > 0).astype(np.float64)
        spec_term = spec[:, None] * ks * c if ks.any() else 0.0
        f = np.broadcast_to(np.asarray(factor, dtype=np.float64), lambert.shape)[:, None]
        out = out + f * (lambert[:, None] * kd * c + spec_term)
    return np.clip(out, 0.0, 1.0)


def fog_factors(depth: np.ndarray, fog: DepthCue | None) -> np.ndarray:
    """Per-vertex fog scale (1 = clear) from the depth along the view direction (spec 8.6)."""
    if fog is None:
        return np.ones(depth.shape[0])
    return np.clip(fog.factor(depth), 0.0, 1.0)
