"""Per-vertex lighting and depth cueing, as OpenGL 1.x fixed function does it (spec 8.4, 8.6, 13.1).

The spec's render chapter (13.1) only says "the usual"; HoloWeb's lights are
GL's eight numbered lights, so the lighting equation is GL's (Gouraud: lit per
vertex, colours interpolated), with a local viewer:

    colour = emissive + global_ambient * Ka
           + sum_i att_i * spot_i * C_i * (max(N.L, 0) * Kd + [N.L > 0] * max(N.H, 0)^shininess * Ks)

Ka and Kd are the geometry's colour (vertex colours, else the Geom colour)
times the material's factors (GL_COLOR_MATERIAL); an ``ambient`` light adds
C_i * Ka only.  att = 1 / (c + l d + q d^2) for local and spot lights; spot =
max(-L.D, 0)^exponent inside the cone (half-angle `spot_cutoff`), 0 outside.
Lighting is one-sided, as GL's default: a surface seen from behind its normal
gets only the ambient and emissive terms.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .frame import DepthCue, LightSource, Surface
from .kernels import kernel_pair, pick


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


_KINDS = {"ambient": 0, "directional": 1, "local": 2, "spot": 3}


def pack_lights(lights: list[LightSource]) -> np.ndarray:
    """(L, 15): kind, colour, position, unit direction, cos(cutoff), exponent, attenuation."""
    out = np.zeros((len(lights), 15))
    for i, light in enumerate(lights):
        d = np.asarray(light.direction, dtype=np.float64)
        d = d / max(float(np.linalg.norm(d)), 1e-300)
        out[i] = (_KINDS[light.kind], *light.color, *light.position, *d, np.cos(light.spot_cutoff),
                  light.spot_exponent, *light.attenuation)
    return out


def _light(rel, normals, colors, ka_f, kd_f, ks, ke, shininess, ambient, lights, out):
    stride = 1 if colors.shape[0] == rel.shape[0] else 0  # per-vertex colours or one for all
    for i in prange(rel.shape[0]):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        nn = np.sqrt(nx * nx + ny * ny + nz * nz)
        if nn > 0:
            nx, ny, nz = nx / nn, ny / nn, nz / nn
        px, py, pz = rel[i, 0], rel[i, 1], rel[i, 2]
        pn = np.sqrt(px * px + py * py + pz * pz)
        vx, vy, vz = (-px / pn, -py / pn, -pz / pn) if pn > 0 else (0.0, 0.0, 1.0)
        c = i * stride
        ar, ag, ab = colors[c, 0] * ka_f[0], colors[c, 1] * ka_f[1], colors[c, 2] * ka_f[2]
        dr, dg, db = colors[c, 0] * kd_f[0], colors[c, 1] * kd_f[1], colors[c, 2] * kd_f[2]
        r = ke[0] + ar * ambient[0]
        g = ke[1] + ag * ambient[1]
        b = ke[2] + ab * ambient[2]
        for k in range(lights.shape[0]):
            kind = int(lights[k, 0])
            if kind == 0:
                r += ar * lights[k, 1]
                g += ag * lights[k, 2]
                b += ab * lights[k, 3]
                continue
            factor = 1.0
            if kind == 1:
                lx, ly, lz = -lights[k, 7], -lights[k, 8], -lights[k, 9]
            else:
                lx, ly, lz = lights[k, 4] - px, lights[k, 5] - py, lights[k, 6] - pz
                d = np.sqrt(lx * lx + ly * ly + lz * lz)
                if d > 0:
                    lx, ly, lz = lx / d, ly / d, lz / d
                factor = 1.0 / max(lights[k, 12] + lights[k, 13] * d + lights[k, 14] * d * d, 1e-12)
                if kind == 3:
                    cos_angle = -(lx * lights[k, 7] + ly * lights[k, 8] + lz * lights[k, 9])
                    if cos_angle < lights[k, 10]:
                        factor = 0.0
                    elif lights[k, 11] != 0.0:
                        factor *= max(cos_angle, 0.0) ** lights[k, 11]
            if factor == 0.0:
                continue
            ndotl = nx * lx + ny * ly + nz * lz
            if ndotl <= 0:
                continue
            hx, hy, hz = lx + vx, ly + vy, lz + vz
            hn = np.sqrt(hx * hx + hy * hy + hz * hz)
            ndoth = max((nx * hx + ny * hy + nz * hz) / hn, 0.0) if hn > 0 else 0.0
            spec = ndoth ** shininess if shininess > 0 else 1.0
            r += factor * lights[k, 1] * (ndotl * dr + spec * ks[0])
            g += factor * lights[k, 2] * (ndotl * dg + spec * ks[1])
            b += factor * lights[k, 3] * (ndotl * db + spec * ks[2])
        out[i, 0] = min(max(r, 0.0), 1.0)
        out[i, 1] = min(max(g, 0.0), 1.0)
        out[i, 2] = min(max(b, 0.0), 1.0)


_LIGHT = kernel_pair(_light)


def light_vertices(positions: np.ndarray, normals: np.ndarray, color: np.ndarray,
                   surface: Surface, lights: list[LightSource], global_ambient,
                   out: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) lit colours (into `out[:, :3]` when given).  positions are relative to the eye
    (world axes), lights too; `color` is (N, 3) per vertex or (3,) for all."""
    n = positions.shape[0]
    colors = np.ascontiguousarray(np.asarray(color, dtype=np.float64).reshape(-1, 3))
    if out is None:
        out = np.empty((n, 3), dtype=np.float32)
    f = lambda v: np.asarray(v, dtype=np.float64)  # noqa: E731
    kernel = pick(_LIGHT, n)
    kernel(np.ascontiguousarray(positions, dtype=np.float64), np.ascontiguousarray(normals, dtype=np.float64),
           colors, f(surface.ambient), f(surface.diffuse), f(surface.specular), f(surface.emissive),
           float(surface.shininess), f(global_ambient), pack_lights(lights), out)
    return out


def fog_factors(depth: np.ndarray, fog: DepthCue | None) -> np.ndarray:
    """Per-vertex fog scale (1 = clear) from the depth along the view direction (spec 8.6)."""
    if fog is None:
        return np.ones(depth.shape[0])
    return np.clip(fog.factor(depth), 0.0, 1.0)
