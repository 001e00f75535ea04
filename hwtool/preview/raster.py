"""The software rasterizer: triangles, lines and points into a depth and colour buffer.

Spec 13.1 leaves render details to "the usual" fixed-function pipeline, so the rules
here are OpenGL 1.x's, the ones llvmpipe follows (the test compares against it):

- Input is in screen space, in *sample* pixels (the supersampled buffer): x right,
  y down, origin at the top-left corner, pixel centres at +0.5.  Per vertex also a
  window depth z in [0, 1] (affine in screen space), 1/w, and `NATTR` attributes
  (`ATTR_*`: rgba, fog factor, texture u v).
- Vertices are snapped to 1/256 pixel (`SUBPIXEL_BITS`, as GL implementations do);
  edge functions are then exact int64 arithmetic, and a top-left fill rule makes
  triangles that share an edge cover each pixel on it exactly once (no cracks, no
  double blending).  Callers keep |x|, |y| under 2**15 pixels (guard-band clipping
  in `clip.py`) so no product overflows.
- Depth test LESS against a float32 depth buffer; attributes are interpolated
  perspective-correct (attr/w and 1/w), depth linearly in screen space.
- Colour = interpolated rgb x texel (GL_MODULATE), then fog
  ``f * colour + (1 - f) * fog_colour`` with f from the eye depth per pixel (triangles)
  or interpolated per vertex (lines, points).  The opaque pass writes colour and depth;
  the blended pass does ``src*a + dst*(1-a)`` without writing depth, so callers
  submit transparent triangles back to front.
- Triangles are binned into horizontal bands of rows; the threads take bands
  interleaved (numba ``prange``), each pixel is owned by one thread and triangles
  stay in submission order inside a band, so the picture is deterministic.

Textures are packed into one float32 array (`pack_textures`): texture i occupies
``data[offset:offset + h*w*4]``, rows top to bottom, described by ``info[i] =
(offset, w, h, wrap_s, wrap_t, filter)``.  Texture coordinates follow GL: v = 0 is the
image's bottom row; sampling is nearest or bilinear (no mipmaps), repeat, clamp
or mirror per axis.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import kernel_pair, pick

SUBPIXEL_BITS = 8
SUBPIXEL = 1 << SUBPIXEL_BITS
HALF = SUBPIXEL // 2
GUARD_PIXELS = 1 << 15
BAND_ROWS = 16
SERIAL_TRIANGLES = 2_000  # fewer triangles are rasterized on one thread (kernels.py)

ATTR_R, ATTR_G, ATTR_B, ATTR_A, ATTR_FOG, ATTR_U, ATTR_V = range(7)
NATTR = 7


def snap(coords: np.ndarray) -> np.ndarray:
    """Screen coordinates (float) -> fixed point int64 with `SUBPIXEL_BITS` fraction bits."""
    return np.rint(np.asarray(coords, dtype=np.float64) * SUBPIXEL).astype(np.int64)


WRAP_REPEAT, WRAP_CLAMP, WRAP_MIRROR = 0, 1, 2  # model.enums.TextureWrap values
FILTER_NEAREST = 0  # model.enums.TextureFilter; LINEAR and MIPMAP sample bilinearly


def pack_textures(images: list[np.ndarray], modes: list[tuple[int, int, int]] | None = None):
    """Pack (h, w, 4) float32 images in [0, 1] into the kernels' (data, info) form.

    `modes[i]` = (wrap_s, wrap_t, filter) with the values of the model's
    TextureWrap / TextureFilter enums (default repeat, repeat, linear).
    """
    info = np.zeros((max(len(images), 1), 6), dtype=np.int64)
    parts, offset = [], 0
    for i, image in enumerate(images):
        h, w = image.shape[:2]
        wrap_s, wrap_t, filt = modes[i] if modes else (WRAP_REPEAT, WRAP_REPEAT, 1)
        info[i] = (offset, w, h, wrap_s, wrap_t, filt)
        parts.append(np.ascontiguousarray(image, dtype=np.float32).reshape(-1))
        offset += h * w * 4
    data = np.concatenate(parts) if parts else np.zeros(4, dtype=np.float32)
    return data, info


def _triangle_bounds(fx, fy, tris, width, height, bounds):
    """Per triangle: its pixel box (x0, x1, y0, y1) inside the viewport, y0 > y1 if empty.

    Degenerate (zero-area) triangles get an empty box, as in GL.
    """
    for t in prange(tris.shape[0]):
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        ax, ay, bx, by, cx, cy = fx[a], fy[a], fx[b], fy[b], fx[c], fy[c]
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        minx = min(ax, min(bx, cx))
        maxx = max(ax, max(bx, cx))
        miny = min(ay, min(by, cy))
        maxy = max(ay, max(by, cy))
        # pixel i is a candidate when its centre i*S + S/2 lies in [min, max]
        x0 = max(0, -((HALF - minx) // SUBPIXEL))
        x1 = min(width - 1, (maxx - HALF) // SUBPIXEL)
        y0 = max(0, -((HALF - miny) // SUBPIXEL))
        y1 = min(height - 1, (maxy - HALF) // SUBPIXEL)
        if area == 0 or x0 > x1:
            y0, y1 = 1, 0
        bounds[t, 0] = x0
        bounds[t, 1] = x1
        bounds[t, 2] = y0
        bounds[t, 3] = y1


_TRIANGLE_BOUNDS = kernel_pair(_triangle_bounds)


@njit(cache=True)
def _bin_into_bands(bounds, band_rows, nbands):
    """Triangle ids per band of rows (CSR: start offsets, ids), submission order kept."""
    counts = np.zeros(nbands + 1, dtype=np.int64)
    n = bounds.shape[0]
    for t in range(n):
        y0, y1 = bounds[t, 2], bounds[t, 3]
        if y0 > y1:
            continue
        for b in range(y0 // band_rows, y1 // band_rows + 1):
            counts[b + 1] += 1
    for b in range(nbands):
        counts[b + 1] += counts[b]
    ids = np.empty(counts[nbands], dtype=np.int32)
    fill = counts[:nbands].copy()
    for t in range(n):
        y0, y1 = bounds[t, 2], bounds[t, 3]
        if y0 > y1:
            continue
        for b in range(y0 // band_rows, y1 // band_rows + 1):
            ids[fill[b]] = t
            fill[b] += 1
    return counts, ids


@njit(cache=True, inline="always")
def _depth_cue(w, fog):
    """Fog scale at eye depth w; fog = (on, front distance, front scale, rear distance, rear scale)."""
    span = fog[3] - fog[1]
    if span <= 0.0:
        t = 1.0 if w >= fog[3] else 0.0
    else:
        t = min(1.0, max(0.0, (w - fog[1]) / span))
    return fog[2] + (fog[4] - fog[2]) * t


@njit(cache=True, inline="always")
def _is_top_left(dx, dy):
    """Top-left fill rule for an edge of a positively oriented triangle (y down)."""
    return dy < 0 or (dy == 0 and dx > 0)


@njit(cache=True, inline="always")
def _wrap(i, n, mode):
    if mode == WRAP_CLAMP:
        return min(max(i, 0), n - 1)
    if mode == WRAP_MIRROR:
        period = 2 * n
        i = i % period
        return i if i < n else period - 1 - i
    return i % n


@njit(cache=True)
def sample_texture(data, info, tex, u, v, out):
    """Texel of texture `tex` at (u, v) into out[0:4]: nearest or bilinear, wrapped per axis."""
    offset, w, h = info[tex, 0], info[tex, 1], info[tex, 2]
    wrap_s, wrap_t, filt = info[tex, 3], info[tex, 4], info[tex, 5]
    x = u * w
    y = (1.0 - v) * h
    if filt == FILTER_NEAREST:
        px = _wrap(int(np.floor(x)), w, wrap_s)
        py = _wrap(int(np.floor(y)), h, wrap_t)
        for k in range(4):
            out[k] = data[offset + (py * w + px) * 4 + k]
        return
    x -= 0.5
    y -= 0.5
    xf = np.floor(x)
    yf = np.floor(y)
    fx = x - xf
    fy = y - yf
    x0 = _wrap(int(xf), w, wrap_s)
    x1 = _wrap(int(xf) + 1, w, wrap_s)
    y0 = _wrap(int(yf), h, wrap_t)
    y1 = _wrap(int(yf) + 1, h, wrap_t)
    for k in range(4):
        p00 = data[offset + (y0 * w + x0) * 4 + k]
        p01 = data[offset + (y0 * w + x1) * 4 + k]
        p10 = data[offset + (y1 * w + x0) * 4 + k]
        p11 = data[offset + (y1 * w + x1) * 4 + k]
        out[k] = (p00 * (1 - fx) + p01 * fx) * (1 - fy) + (p10 * (1 - fx) + p11 * fx) * fy


def _raster_bands(fx, fy, z, iw, attr, tris, tri_tex, bounds, band_start, band_ids,
                  band_rows, tex_data, tex_info, fog_color, fog, color, depth, blend, nthreads):
    height, width = depth.shape
    nbands = band_start.shape[0] - 1
    for worker in prange(nthreads):
        texel = np.empty(4, dtype=np.float64)
        value = np.empty(NATTR, dtype=np.float64)
        for band in range(worker, nbands, nthreads):
            row0 = band * band_rows
            row1 = min(height - 1, row0 + band_rows - 1)
            for k in range(band_start[band], band_start[band + 1]):
                t = band_ids[k]
                i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
                area = (fx[i1] - fx[i0]) * (fy[i2] - fy[i0]) - (fy[i1] - fy[i0]) * (fx[i2] - fx[i0])
                if area < 0:
                    i1, i2 = i2, i1
                    area = -area
                x0, x1 = bounds[t, 0], bounds[t, 1]
                y0 = max(bounds[t, 2], row0)
                y1 = min(bounds[t, 3], row1)
                ax, ay, bx, by, cx, cy = fx[i0], fy[i0], fx[i1], fy[i1], fx[i2], fy[i2]
                # E_i: edge opposite vertex i, E(p) = A*px + B*py + C, >= bias inside
                a0, b0 = by - cy, cx - bx
                a1, b1 = cy - ay, ax - cx
                a2, b2 = ay - by, bx - ax
                c0 = -(a0 * bx + b0 * by)
                c1 = -(a1 * cx + b1 * cy)
                c2 = -(a2 * ax + b2 * ay)
                bias0 = 0 if _is_top_left(cx - bx, cy - by) else 1
                bias1 = 0 if _is_top_left(ax - cx, ay - cy) else 1
                bias2 = 0 if _is_top_left(bx - ax, by - ay) else 1
                inv_area = 1.0 / area
                z0, z1, z2 = z[i0], z[i1], z[i2]
                w0, w1, w2 = iw[i0], iw[i1], iw[i2]
                tex = tri_tex[t]
                nat = NATTR if tex >= 0 else ATTR_FOG + 1
                px0 = x0 * SUBPIXEL + HALF
                for y in range(y0, y1 + 1):
                    py = y * SUBPIXEL + HALF
                    e0 = a0 * px0 + b0 * py + c0
                    e1 = a1 * px0 + b1 * py + c1
                    e2 = a2 * px0 + b2 * py + c2
                    for x in range(x0, x1 + 1):
                        if e0 >= bias0 and e1 >= bias1 and e2 >= bias2:
                            l0 = e0 * inv_area
                            l1 = e1 * inv_area
                            l2 = e2 * inv_area
                            zz = np.float32(l0 * z0 + l1 * z1 + l2 * z2)
                            if zz < depth[y, x]:
                                p0 = l0 * w0
                                p1 = l1 * w1
                                p2 = l2 * w2
                                s = 1.0 / (p0 + p1 + p2)
                                p0 *= s
                                p1 *= s
                                p2 *= s
                                for j in range(nat):
                                    value[j] = p0 * attr[i0, j] + p1 * attr[i1, j] + p2 * attr[i2, j]
                                r, g, b_, a = value[0], value[1], value[2], value[3]
                                if tex >= 0:
                                    sample_texture(tex_data, tex_info, tex, value[ATTR_U], value[ATTR_V], texel)
                                    r *= texel[0]
                                    g *= texel[1]
                                    b_ *= texel[2]
                                    a *= texel[3]
                                f = value[ATTR_FOG] if fog[0] == 0.0 else _depth_cue(s, fog)
                                f = min(1.0, max(0.0, f))
                                r = f * r + (1 - f) * fog_color[0]
                                g = f * g + (1 - f) * fog_color[1]
                                b_ = f * b_ + (1 - f) * fog_color[2]
                                if blend:
                                    a = min(1.0, max(0.0, a))
                                    color[y, x, 0] = r * a + color[y, x, 0] * (1 - a)
                                    color[y, x, 1] = g * a + color[y, x, 1] * (1 - a)
                                    color[y, x, 2] = b_ * a + color[y, x, 2] * (1 - a)
                                else:
                                    color[y, x, 0] = r
                                    color[y, x, 1] = g
                                    color[y, x, 2] = b_
                                    depth[y, x] = zz
                        e0 += a0 * SUBPIXEL
                        e1 += a1 * SUBPIXEL
                        e2 += a2 * SUBPIXEL


_RASTER_BANDS = kernel_pair(_raster_bands)


def _workers() -> int:
    import numba
    return numba.get_num_threads()


def draw_triangles(x, y, z, iw, attr, tris, color, depth, *, tri_tex=None, textures=None,
                   fog_color=(0.0, 0.0, 0.0), fog=None, blend=False) -> None:
    """Rasterize triangles into `color` (H, W, 3) float32 and `depth` (H, W) float32.

    x, y: screen positions in sample pixels; z: window depth; iw: 1/w; attr (N, NATTR)
    float; tris (T, 3) int vertex indices; tri_tex (T,) texture index or -1;
    textures = pack_textures(...) output.  blend=True: alpha-blend, no depth writes.
    fog = (front distance, front scale, rear distance, rear scale): fog per pixel from the
    interpolated eye depth (GL's per-fragment fog); None: the ATTR_FOG attribute's factor.
    """
    tris = np.ascontiguousarray(tris, dtype=np.int32).reshape(-1, 3)
    if tris.shape[0] == 0:
        return
    height, width = depth.shape
    fx, fy = snap(x), snap(y)
    bounds = np.empty((tris.shape[0], 4), dtype=np.int32)
    pick(_TRIANGLE_BOUNDS, tris.shape[0])(fx, fy, tris, width, height, bounds)
    nbands = (height + BAND_ROWS - 1) // BAND_ROWS
    band_start, band_ids = _bin_into_bands(bounds, BAND_ROWS, nbands)
    if tri_tex is None:
        tri_tex = np.full(tris.shape[0], -1, dtype=np.int32)
    tex_data, tex_info = textures if textures is not None else pack_textures([])
    parallel = tris.shape[0] >= SERIAL_TRIANGLES
    (_RASTER_BANDS[0] if parallel else _RASTER_BANDS[1])(fx, fy, np.ascontiguousarray(z, dtype=np.float64),
                  np.ascontiguousarray(iw, dtype=np.float64),
                  np.ascontiguousarray(attr, dtype=np.float32), tris,
                  np.ascontiguousarray(tri_tex, dtype=np.int32), bounds, band_start, band_ids,
                  BAND_ROWS, tex_data, tex_info, np.asarray(fog_color, dtype=np.float64),
                  np.array([0.0, 0.0, 1.0, 0.0, 1.0] if fog is None else [1.0, *fog], dtype=np.float64),
                  color, depth, bool(blend), _workers() if parallel else 1)


@njit(cache=True, inline="always")
def _plot(x, y, zz, r, g, b, a, f, fog_color, color, depth):
    height, width = depth.shape
    if x < 0 or y < 0 or x >= width or y >= height or not zz < depth[y, x]:
        return
    f = min(1.0, max(0.0, f))
    r = f * r + (1 - f) * fog_color[0]
    g = f * g + (1 - f) * fog_color[1]
    b = f * b + (1 - f) * fog_color[2]
    if a < 1.0:
        a = max(0.0, a)
        color[y, x, 0] = r * a + color[y, x, 0] * (1 - a)
        color[y, x, 1] = g * a + color[y, x, 1] * (1 - a)
        color[y, x, 2] = b * a + color[y, x, 2] * (1 - a)
    else:
        color[y, x, 0] = r
        color[y, x, 1] = g
        color[y, x, 2] = b
        depth[y, x] = zz


@njit(cache=True)
def _raster_lines(x, y, z, iw, attr, lines, width_px, fog_color, color, depth):
    """DDA lines `width_px` sample pixels wide (along the minor axis), depth-tested."""
    for k in range(lines.shape[0]):
        i, j = lines[k, 0], lines[k, 1]
        dx = x[j] - x[i]
        dy = y[j] - y[i]
        steps = int(max(abs(dx), abs(dy))) + 1
        major_x = abs(dx) >= abs(dy)
        for s in range(steps + 1):
            t = s / steps
            px = x[i] + dx * t
            py = y[i] + dy * t
            zz = np.float32(z[i] + (z[j] - z[i]) * t)
            # perspective-correct weight of the far end
            q = t * iw[j] / ((1 - t) * iw[i] + t * iw[j])
            r = attr[i, 0] + (attr[j, 0] - attr[i, 0]) * q
            g = attr[i, 1] + (attr[j, 1] - attr[i, 1]) * q
            b = attr[i, 2] + (attr[j, 2] - attr[i, 2]) * q
            a = attr[i, 3] + (attr[j, 3] - attr[i, 3]) * q
            f = attr[i, 4] + (attr[j, 4] - attr[i, 4]) * q
            cx = int(np.floor(px))
            cy = int(np.floor(py))
            for o in range(width_px):
                off = o - width_px // 2
                if major_x:
                    _plot(cx, cy + off, zz, r, g, b, a, f, fog_color, color, depth)
                else:
                    _plot(cx + off, cy, zz, r, g, b, a, f, fog_color, color, depth)


@njit(cache=True)
def _raster_points(x, y, z, attr, points, size_px, fog_color, color, depth):
    """Square points `size_px` sample pixels wide, centred on the vertex."""
    for k in range(points.shape[0]):
        i = points[k]
        x0 = int(np.floor(x[i] - size_px / 2 + 0.5))
        y0 = int(np.floor(y[i] - size_px / 2 + 0.5))
        zz = np.float32(z[i])
        for yy in range(y0, y0 + size_px):
            for xx in range(x0, x0 + size_px):
                _plot(xx, yy, zz, attr[i, 0], attr[i, 1], attr[i, 2], attr[i, 3], attr[i, 4],
                      fog_color, color, depth)


def draw_lines(x, y, z, iw, attr, lines, color, depth, *, width_px=1, fog_color=(0.0, 0.0, 0.0)) -> None:
    """Rasterize line segments (L, 2) vertex indices; lines are unlit (spec 11.1)."""
    lines = np.ascontiguousarray(lines, dtype=np.int32).reshape(-1, 2)
    if lines.shape[0]:
        _raster_lines(np.asarray(x, np.float64), np.asarray(y, np.float64), np.asarray(z, np.float64),
                      np.asarray(iw, np.float64), np.ascontiguousarray(attr, np.float32), lines,
                      int(width_px), np.asarray(fog_color, np.float64), color, depth)


def draw_points(x, y, z, attr, points, color, depth, *, size_px=1, fog_color=(0.0, 0.0, 0.0)) -> None:
    """Rasterize points (P,) vertex indices as squares; points are unlit (spec 11.1)."""
    points = np.ascontiguousarray(points, dtype=np.int32).reshape(-1)
    if points.shape[0]:
        _raster_points(np.asarray(x, np.float64), np.asarray(y, np.float64), np.asarray(z, np.float64),
                       np.ascontiguousarray(attr, np.float32), points, int(size_px),
                       np.asarray(fog_color, np.float64), color, depth)
