"""A Frame seen by a Camera -> pixels: vertex stage, clipping, rasterization, resolve.

The vertex stage (numba kernels in `vertex.py`, `shading.py`): positions relative
to the eye (float64, small near the viewer), per-vertex lighting, clip-space
(x, y, w).  All opaque triangles of the frame go to the rasterizer in one call;
transparent ones (opacity < 1, vertex alpha, textures with alpha) are sorted
back to front by centroid depth and blended afterwards (spec 7.9).  Lines and
points are unlit (spec 11.1).  Fog (spec 8.6) is per pixel on triangles, per vertex
on lines and points.  Supersampling renders at ``k x k`` samples per
pixel and box-filters down (`samples` = k*k).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np

from . import clip as clipping
from . import raster
from .background import background as background_image
from .camera import Camera
from .frame import Frame, Mesh
from .shading import fog_factors, light_vertices, vertex_normals
from .vertex import eye_and_clip, to_screen

MAX_SAMPLE_PIXELS = 16384  # per axis, keeps the rasterizer's fixed point in range
POINT_PIXELS = 2  # points are squares this many output pixels wide (GL would draw 1: too faint for a preview)


@dataclasses.dataclass
class RenderResult:
    image: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H*k, W*k) float32 window depth, 1.0 = background
    stats: dict


@functools.lru_cache(maxsize=4)
def _packed(textures: tuple) -> tuple[np.ndarray, np.ndarray]:
    """The frame's textures in the rasterizer's packed form, reused while the same images recur
    (every frame of an animation, every view of a diff)."""
    return raster.pack_textures([t.pixels for t in textures], [(t.wrap_s, t.wrap_t, t.filter) for t in textures])


def samples_per_axis(samples: int) -> int:
    """k for `samples` = k*k samples per pixel (1, 4, 9, 16, ...)."""
    k = math.isqrt(max(int(samples), 1))
    return k if k * k == samples else max(k, 1)


@dataclasses.dataclass
class _Batch:
    clip: list = dataclasses.field(default_factory=list)
    attr: list = dataclasses.field(default_factory=list)
    prims: list = dataclasses.field(default_factory=list)
    tex: list = dataclasses.field(default_factory=list)
    count: int = 0

    def add(self, clip, attr, prims, tex=-1):
        self.clip.append(clip)
        self.attr.append(attr)
        self.prims.append(prims + self.count)
        self.tex.append(np.full(len(prims), tex, dtype=np.int32))
        self.count += len(clip)

    def arrays(self, width):
        if not self.clip:
            return None
        return (np.concatenate(self.clip), np.concatenate(self.attr).astype(np.float32),
                np.concatenate(self.prims).reshape(-1, width), np.concatenate(self.tex))


def _vertex_colors(mesh: Mesh, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(rgb (N, 3) or (3,) for all, alpha (N,)) before lighting: vertex colours else the Geom colour."""
    if mesh.colors is not None and len(mesh.colors) == n:
        c = np.asarray(mesh.colors, dtype=np.float64)
        alpha = c[:, 3] if c.shape[1] > 3 else np.ones(n)
        return c[:, :3], alpha * mesh.opacity
    return np.asarray(mesh.color, dtype=np.float64), np.full(n, float(mesh.opacity))


def render(frame: Frame, camera: Camera, width: int, height: int, samples: int = 1) -> RenderResult:
    """Rasterize `frame` as `camera` sees it into a width x height picture."""
    start = time.perf_counter()
    k = samples_per_axis(samples)
    sw, sh = width * k, height * k
    if sw > MAX_SAMPLE_PIXELS or sh > MAX_SAMPLE_PIXELS:
        from ..errors import UsageError
        raise UsageError(f"{width}x{height} with {k * k} samples exceeds {MAX_SAMPLE_PIXELS} samples per axis",
                         code="HW-E-PREVIEW-SIZE")
    env = frame.environment
    background = np.asarray(env.background, dtype=np.float32)
    backdrop = background_image(env, camera, width, height, k)
    if backdrop is None:
        color = np.empty((sh, sw, 3), dtype=np.float32)
        color[:] = background
    else:
        color = np.ascontiguousarray(backdrop, dtype=np.float32)
    depth = np.ones((sh, sw), dtype=np.float32)

    eye = np.asarray(camera.eye, dtype=np.float64)
    basis = camera.basis()
    fx, fy = camera.focal(width, height)
    lights = []
    for light in env.lights:
        pos = np.asarray(light.position, dtype=np.float64)
        direction = np.asarray(light.direction, dtype=np.float64)
        if light.eye_fixed:
            pos, direction = basis @ pos, basis @ direction
        else:
            pos = pos - eye
        lights.append(dataclasses.replace(light, position=tuple(pos), direction=tuple(direction)))
    texture_alpha = [t.has_alpha for t in frame.textures]

    opaque, blended, lines, points = _Batch(), _Batch(), _Batch(), _Batch()
    for mesh in frame.meshes:
        n = len(mesh.positions)
        if n == 0:
            continue
        rel, clip = eye_and_clip(mesh.positions, eye, basis, fx, fy)
        w = clip[:, 2]
        rgb, alpha = _vertex_colors(mesh, n)
        attr = np.zeros((n, raster.NATTR), dtype=np.float32)
        attr[:, raster.ATTR_A] = alpha
        attr[:, raster.ATTR_FOG] = fog_factors(w, env.fog)
        tex = mesh.texture if 0 <= mesh.texture < len(frame.textures) else -1
        if tex >= 0 and mesh.texcoords is not None and len(mesh.texcoords) == n:
            attr[:, raster.ATTR_U:raster.ATTR_V + 1] = mesh.texcoords
        else:
            tex = -1
        tris = np.asarray(mesh.triangles, dtype=np.int32).reshape(-1, 3)
        if len(tris):
            tri_attr = attr.copy()
            tri_attr[:, raster.ATTR_FOG] = 1.0  # triangles are fogged per pixel
            if mesh.lit:
                normals = mesh.normals if mesh.normals is not None and len(mesh.normals) == n \
                    else vertex_normals(np.asarray(mesh.positions, dtype=np.float64), tris)
                light_vertices(rel, normals, rgb, mesh.surface, lights, env.ambient, out=tri_attr)
            else:
                tri_attr[:, :3] = rgb
            transparent = mesh.opacity < 1.0 or bool((alpha < 1.0).any()) or (tex >= 0 and texture_alpha[tex])
            (blended if transparent else opaque).add(clip, tri_attr, tris, tex)
        unlit = attr.copy()
        unlit[:, :3] = rgb
        if len(mesh.lines):
            lines.add(clip, unlit, np.asarray(mesh.lines, dtype=np.int32).reshape(-1, 2))
        if len(mesh.points):
            points.add(clip, unlit, np.asarray(mesh.points, dtype=np.int32).reshape(-1))

    near, far = camera.near, camera.far
    guard_x = raster.GUARD_PIXELS / sw
    guard_y = raster.GUARD_PIXELS / sh
    planes = clipping.clip_planes(near, far, guard_x, guard_y)
    textures = _packed(tuple(frame.textures))
    fog_color = background.astype(np.float64)
    fog = None if env.fog is None else (env.fog.front_distance, env.fog.front_scale,
                                        env.fog.rear_distance, env.fog.rear_scale)
    stats = {"triangles_in": 0, "triangles_drawn": 0, "lines": 0, "points": 0}

    def screen(c):
        return to_screen(c, sw, sh, near, far)

    for batch, blend in ((opaque, False), (blended, True)):
        arrays = batch.arrays(3)
        if arrays is None:
            continue
        c, a, tris, tex = arrays
        stats["triangles_in"] += len(tris)
        c, a, tris, source = clipping.clip_triangles(c, a, tris, planes)
        tex = tex[source]
        if blend and len(tris):
            order = np.argsort(-c[tris, 2].sum(axis=1), kind="stable")
            tris, tex = tris[order], tex[order]
        stats["triangles_drawn"] += len(tris)
        x, y, z, iw = screen(c)
        raster.draw_triangles(x, y, z, iw, a, tris, color, depth, tri_tex=tex, textures=textures,
                              fog_color=fog_color, fog=fog, blend=blend)
    arrays = lines.arrays(2)
    if arrays is not None:
        c, a, segs, _ = arrays
        c, a, segs = clipping.clip_lines(c, a, segs, planes)
        stats["lines"] = len(segs)
        x, y, z, iw = screen(c)
        raster.draw_lines(x, y, z, iw, a, segs, color, depth, width_px=k, fog_color=fog_color)
    arrays = points.arrays(1)
    if arrays is not None:
        c, a, pts, _ = arrays
        pts = clipping.clip_points(c, pts, planes)
        stats["points"] = len(pts)
        x, y, z, iw = screen(c)
        raster.draw_points(x, y, z, a, pts, color, depth, size_px=POINT_PIXELS * k, fog_color=fog_color)

    if env.fade is not None:  # spec 8.3 fade: (1 - level) * scene + level * colour
        fade_color, level = env.fade
        color = color * (1.0 - level) + np.asarray(fade_color, dtype=np.float32) * level
    image = color.reshape(height, k, width, k, 3).mean(axis=(1, 3)) if k > 1 else color
    image = np.clip(image * 255.0 + 0.5, 0, 255).astype(np.uint8)
    stats["render_ms"] = round((time.perf_counter() - start) * 1000.0, 3)
    return RenderResult(image, depth, stats)
