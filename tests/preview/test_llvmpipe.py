"""hwtool's rasterizer against Mesa llvmpipe: same triangles, same camera (skips without llvmpipe)."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.preview.camera import Camera, fit_bounds, look_rotation
from hwtool.preview.frame import Frame, LightSource, Mesh, Surface
from hwtool.preview.render import render

from gl_peer import GLPeer, available  # tests/preview is on sys.path (pytest rootdir-relative import)

pytestmark = pytest.mark.llvmpipe

W, H = 256, 192


@pytest.fixture(scope="module")
def gl():
    if available() is None:
        pytest.skip("moderngl with an EGL llvmpipe context is not available")
    peer = GLPeer()
    yield peer
    peer.release()


def _icosphere(subdivisions=4, radius=50.0):
    import trimesh
    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return s.vertices.copy(), s.faces.astype(np.int32), s.vertex_normals.copy()


def _soup(n=3000, seed=7):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-60, 60, size=(n, 1, 3))
    p = (centers + rng.normal(scale=8.0, size=(n, 3, 3))).reshape(-1, 3)
    return p, np.arange(3 * n, dtype=np.int32).reshape(-1, 3)


def _unlit_frame(p, t):
    frame = Frame([Mesh(positions=p, triangles=t, lit=False)])
    frame.environment.background = (0.0, 0.0, 0.0)
    return frame


def _compare_silhouettes(gl, p, t, camera):
    ours = render(_unlit_frame(p, t), camera, W, H)
    _, depth = gl.render(p, t, camera, W, H)
    mine, theirs = ours.depth < 1.0, depth < 1.0
    agreement = float((mine == theirs).mean())
    both = mine & theirs
    return agreement, np.abs(ours.depth[both] - depth[both]), int(mine.sum())


def test_silhouettes_and_depth_of_a_triangle_soup_agree(gl):
    p, t = _soup()
    camera = fit_bounds(p.min(axis=0), p.max(axis=0), aspect=W / H)
    agreement, depth_error, covered = _compare_silhouettes(gl, p, t, camera)
    assert covered > W * H * 0.1
    assert agreement >= 0.995
    assert np.percentile(depth_error, 99) < 1e-3


def test_silhouettes_agree_where_triangles_cross_the_near_plane(gl):
    """A ground grid running under and behind the camera: near-plane clipping against GL's."""
    xs = np.linspace(-2000, 2000, 21)
    gx, gz = np.meshgrid(xs, xs)
    p = np.stack([gx.ravel(), np.full(gx.size, -100.0), gz.ravel()], axis=1)
    idx = np.arange(gx.size).reshape(gx.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    t = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)]).astype(np.int32)
    sphere_p, sphere_t, _ = _icosphere(3, 40.0)
    t = np.concatenate([t, sphere_t + len(p)])
    p = np.concatenate([p, sphere_p + (0, -40, -300)])
    camera = Camera(eye=(30.0, 20.0, 150.0), rotation=look_rotation((-0.1, -0.25, -1.0)), fov_y=60.0,
                    near=5.0, far=3000.0)
    agreement, depth_error, covered = _compare_silhouettes(gl, p, t, camera)
    assert W * H * 0.2 < covered < W * H
    assert agreement >= 0.995
    assert np.percentile(depth_error, 99) < 1e-3


def test_shading_of_a_lit_sphere_is_within_a_few_grey_levels(gl):
    p, t, n = _icosphere(5)
    grey = 0.8
    light_dir, ambient, specular, shininess = (-0.5, -1.0, -0.7), (0.1, 0.1, 0.1), (0.5, 0.5, 0.5), 20.0
    mesh = Mesh(positions=p, triangles=t, normals=n, color=(grey, grey, grey),
                surface=Surface(specular=specular, shininess=shininess))
    frame = Frame([mesh])
    frame.environment.background = (0.0, 0.0, 0.0)
    frame.environment.ambient = ambient
    frame.environment.lights = [LightSource("directional", direction=light_dir)]
    camera = fit_bounds(p.min(axis=0), p.max(axis=0), aspect=W / H)
    ours = render(frame, camera, W, H)
    color, depth = gl.render(p, t, camera, W, H, normals=n, colors=np.full((len(p), 3), grey),
                             light_dir=light_dir, ambient=ambient, specular=specular,
                             shininess=shininess, lit=True)
    theirs = np.clip(color * 255.0 + 0.5, 0, 255).astype(np.uint8)
    both = (ours.depth < 1.0) & (depth < 1.0)
    assert both.sum() > 5000
    diff = np.abs(ours.image.astype(int) - theirs.astype(int))[both]
    assert diff.max() <= 3
    assert diff.mean() < 0.5
    # the picture is really shaded: a wide range of grey levels
    assert np.ptp(ours.image[both][:, 0]) > 150
