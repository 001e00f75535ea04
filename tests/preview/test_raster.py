"""The rasterizer on plain arrays: coverage rules, depth order, perspective, clipping, lines, points."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.preview import clip as clipping
from hwtool.preview import raster


def _buffers(w, h, background=0.0):
    color = np.full((h, w, 3), background, dtype=np.float32)
    depth = np.ones((h, w), dtype=np.float32)
    return color, depth


def _attr(n, rgb=(1.0, 1.0, 1.0), alpha=1.0):
    a = np.zeros((n, raster.NATTR), dtype=np.float32)
    a[:, :3] = rgb
    a[:, raster.ATTR_A] = alpha
    a[:, raster.ATTR_FOG] = 1.0
    return a


def _jittered_grid(w, h, cells, seed):
    """A triangulated grid over [-2, w+2] x [-2, h+2] with jittered inner vertices."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(-2, w + 2, cells + 1)
    ys = np.linspace(-2, h + 2, cells + 1)
    gx, gy = np.meshgrid(xs, ys)
    jitter = rng.uniform(-0.2, 0.2, size=gx.shape + (2,)) * (xs[1] - xs[0])
    jitter[[0, -1], :, :] = 0
    jitter[:, [0, -1], :] = 0
    x = (gx + jitter[..., 0]).ravel()
    y = (gy + jitter[..., 1]).ravel()
    idx = np.arange(x.size).reshape(gx.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    flip = (rng.random(a.size) < 0.5)[:, None]  # both diagonals
    t1 = np.where(flip, np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(flip, np.stack([a, d, c], 1), np.stack([b, d, c], 1))
    tris = np.concatenate([t1, t2])
    reverse = rng.random(len(tris)) < 0.5  # both windings
    tris[reverse] = tris[reverse][:, ::-1]
    return x, y, tris.astype(np.int32)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shared_edges_cover_every_pixel_exactly_once(seed):
    """A watertight mesh blended at alpha 0.5 over black: every pixel is 0.5, none 0 or 0.75."""
    w, h = 61, 47
    x, y, tris = _jittered_grid(w, h, 9, seed)
    color, depth = _buffers(w, h)
    n = x.size
    raster.draw_triangles(x, y, np.full(n, 0.5), np.ones(n), _attr(n, alpha=0.5), tris,
                          color, depth, blend=True)
    assert np.all(color[..., 0] == np.float32(0.5))


def test_top_left_rule_on_pixel_centres():
    """A square whose edges pass through pixel centres keeps its top and left edges only."""
    x = np.array([0.5, 2.5, 0.5, 2.5])
    y = np.array([0.5, 0.5, 2.5, 2.5])
    color, depth = _buffers(4, 4)
    raster.draw_triangles(x, y, np.full(4, 0.5), np.ones(4), _attr(4), np.array([[0, 1, 2], [1, 3, 2]]),
                          color, depth)
    covered = color[..., 0] > 0
    expected = np.zeros((4, 4), bool)
    expected[0:2, 0:2] = True
    assert np.array_equal(covered, expected)


def test_degenerate_and_offscreen_triangles_draw_nothing():
    x = np.array([1.0, 5.0, 9.0, -50.0, -40.0, -45.0])
    y = np.array([1.0, 5.0, 9.0, 2.0, 2.0, 8.0])
    color, depth = _buffers(10, 10)
    raster.draw_triangles(x, y, np.full(6, 0.5), np.ones(6), _attr(6), np.array([[0, 1, 2], [3, 4, 5]]),
                          color, depth)
    assert not color.any() and np.all(depth == 1.0)


@pytest.mark.parametrize("order", [(0, 1), (1, 0)])
def test_depth_test_keeps_the_nearer_triangle_in_any_order(order):
    x = np.array([0.0, 16.0, 0.0, 0.0, 16.0, 16.0])
    y = np.array([0.0, 0.0, 16.0, 0.0, 0.0, 16.0])
    z = np.array([0.3, 0.3, 0.3, 0.6, 0.6, 0.6])
    attr = np.concatenate([_attr(3, (1, 0, 0)), _attr(3, (0, 0, 1))])
    tris = np.array([[0, 1, 2], [3, 4, 5]])[list(order)]
    color, depth = _buffers(16, 16)
    raster.draw_triangles(x, y, z, np.ones(6), attr, tris, color, depth)
    # the overlap (above the anti-diagonal and below the diagonal) is red: the near one
    overlap = color[2, 10]
    assert tuple(overlap) == (1.0, 0.0, 0.0)
    assert depth[2, 10] == np.float32(0.3)
    assert tuple(color[12, 14]) == (0.0, 0.0, 1.0)


def test_attributes_are_perspective_correct():
    """A floor plane receding from the eye: the attribute (world z) matches ray casting, not affine."""
    w, h, near, far = 64, 64, 1.0, 100.0
    f = 1.0 / np.tan(np.radians(30))
    world = np.array([[-10.0, -1.0, -1.5], [10.0, -1.0, -1.5], [0.0, -1.0, -60.0]])
    wc = -world[:, 2]
    cx, cy = f * world[:, 0], f * world[:, 1]
    sx = (cx / wc * 0.5 + 0.5) * w
    sy = (0.5 - cy / wc * 0.5) * h
    z = far / (far - near) * (1 - near / wc)
    attr = _attr(3)
    attr[:, 0] = -world[:, 2] / 60.0  # red = distance / 60
    color, depth = _buffers(w, h)
    raster.draw_triangles(sx, sy, z, 1.0 / wc, attr, np.array([[0, 1, 2]]), color, depth)
    ys, xs = np.nonzero(depth < 1)
    assert len(ys) > 100
    # analytic: the ray through the pixel centre hits y = -1 at distance 1 / (ndc_y / f)
    ndc_y = 1.0 - 2.0 * (ys + 0.5) / h
    expected = (1.0 / (-ndc_y / f)) / 60.0
    got = color[ys, xs, 0]
    assert np.max(np.abs(got - expected)) < 2e-3
    # and affine interpolation would be far off (the test can tell the difference)
    l = np.linalg.solve(np.stack([sx, sy, np.ones(3)]), np.stack([xs + 0.5, ys + 0.5, np.ones_like(xs)]))
    affine = attr[:, 0] @ l
    assert np.max(np.abs(affine - expected)) > 0.05


def test_near_plane_clipping_cuts_a_triangle_into_a_quad():
    near = 1.0
    planes = clipping.clip_planes(near, 100.0, 100.0, 100.0)
    clip = np.array([[0.0, 0.0, 5.0], [2.0, 0.0, 5.0], [0.0, 0.0, -3.0]])
    attr = np.array([[0.0], [1.0], [2.0]], dtype=np.float32)
    c, a, tris, source = clipping.clip_triangles(clip, attr, np.array([[0, 1, 2]]), planes)
    assert len(tris) == 2 and list(source) == [0, 0]
    used = np.unique(tris)
    assert np.all(c[used, 2] >= near - 1e-12)
    on_plane = used[np.isclose(c[used, 2], near)]
    assert len(on_plane) == 2
    # attributes interpolated where the edges cross w = near: t = (5-1)/8 = 0.5 along both edges
    assert sorted(np.round(a[on_plane, 0], 6)) == [1.0, 1.5]


def test_triangles_wholly_outside_are_dropped_and_inside_kept_as_they_are():
    planes = clipping.clip_planes(1.0, 10.0, 100.0, 100.0)
    clip = np.array([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0], [0.0, 1.0, 5.0],
                     [0.0, 0.0, 20.0], [1.0, 0.0, 30.0], [0.0, 1.0, 40.0]])
    attr = np.zeros((6, 1), dtype=np.float32)
    c, a, tris, source = clipping.clip_triangles(clip, attr, np.array([[0, 1, 2], [3, 4, 5]]), planes)
    assert tris.tolist() == [[0, 1, 2]] and source.tolist() == [0] and len(c) == 6


def test_lines_are_clipped_and_drawn():
    planes = clipping.clip_planes(1.0, 100.0, 100.0, 100.0)
    clip = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, -5.0]])
    attr = np.zeros((2, raster.NATTR), dtype=np.float32)
    c, a, segs = clipping.clip_lines(clip, attr, np.array([[0, 1]]), planes)
    assert len(segs) == 1 and np.isclose(c[segs[0]][:, 2], [5.0, 1.0]).all()
    x = np.array([2.0, 13.0])
    y = np.array([5.5, 5.5])
    color, depth = _buffers(16, 10)
    raster.draw_lines(x, y, np.full(2, 0.5), np.ones(2), _attr(2, (0, 1, 0)), np.array([[0, 1]]), color, depth)
    rows, cols = np.nonzero(color[..., 1] > 0)
    assert set(rows) == {5} and cols.min() == 2 and cols.max() == 13


def test_points_are_squares_of_the_given_size():
    color, depth = _buffers(10, 10)
    raster.draw_points(np.array([4.5]), np.array([4.5]), np.array([0.5]), _attr(1), np.array([0]),
                       color, depth, size_px=3)
    rows, cols = np.nonzero(color[..., 0] > 0)
    assert sorted(set(rows)) == [3, 4, 5] and sorted(set(cols)) == [3, 4, 5]


def _textured_quad(image, modes, uv_max=1.0, size=8):
    x = np.array([0.0, size, 0.0, size])
    y = np.array([0.0, 0.0, size, size])
    attr = _attr(4)
    attr[:, raster.ATTR_U] = np.array([0, 1, 0, 1]) * uv_max
    attr[:, raster.ATTR_V] = np.array([1, 1, 0, 0]) * uv_max  # top of the screen is v = uv_max
    color, depth = _buffers(size, size)
    raster.draw_triangles(x, y, np.full(4, 0.5), np.ones(4), attr, np.array([[0, 1, 2], [1, 3, 2]]),
                          color, depth, tri_tex=np.zeros(2, np.int32),
                          textures=raster.pack_textures([image], [modes]))
    return color


def test_texture_is_sampled_with_v_up():
    """A 2x2 texture on a full-screen quad: v = 0 is the image's bottom row (GL)."""
    image = np.zeros((2, 2, 4), dtype=np.float32)
    image[0, 0] = (1, 0, 0, 1)   # top-left red
    image[0, 1] = (0, 1, 0, 1)   # top-right green
    image[1, 0] = (0, 0, 1, 1)   # bottom-left blue
    image[1, 1] = (1, 1, 1, 1)
    color = _textured_quad(image, (raster.WRAP_REPEAT, raster.WRAP_REPEAT, raster.FILTER_NEAREST))
    assert np.allclose(color[0, 0], (1, 0, 0)) and np.allclose(color[0, 7], (0, 1, 0))
    assert np.allclose(color[7, 0], (0, 0, 1)) and np.allclose(color[7, 7], (1, 1, 1))
    # bilinear: at the quad's centre all four texels weigh 1/4
    smooth = _textured_quad(image, (raster.WRAP_CLAMP, raster.WRAP_CLAMP, 1), size=9)
    assert np.allclose(smooth[4, 4], (0.5, 0.5, 0.5), atol=1e-6)
    # clamp keeps the corner texel at the corner pixel, repeat blends in the opposite edge
    assert np.allclose(smooth[0, 0], (1, 0, 0))


@pytest.mark.parametrize("wrap, expected", [(0, [1, 0, 1, 0]), (1, [1, 0, 0, 0]), (2, [1, 0, 0, 1])])
def test_texture_wrap_modes(wrap, expected):
    """u from 0 to 2 across a 1x2 texture (white, black): repeat, clamp, mirror."""
    image = np.zeros((1, 2, 4), dtype=np.float32)
    image[0, 0] = (1, 1, 1, 1)
    image[0, 1] = (0, 0, 0, 1)
    color = _textured_quad(image, (wrap, wrap, raster.FILTER_NEAREST), uv_max=2.0)
    assert color[4, 1::2, 0].tolist() == expected


def test_fog_mixes_toward_the_fog_colour():
    color, depth = _buffers(4, 4)
    attr = _attr(4, (1, 0, 0))
    attr[:, raster.ATTR_FOG] = 0.25
    raster.draw_triangles(np.array([0.0, 4, 0, 4]), np.array([0.0, 0, 4, 4]), np.full(4, 0.5), np.ones(4),
                          attr, np.array([[0, 1, 2], [1, 3, 2]]), color, depth, fog_color=(0, 0, 1))
    assert np.allclose(color[1, 1], (0.25, 0, 0.75))
