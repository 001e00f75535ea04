"""The render pipeline on Frames: lighting terms, blending order, supersampling, background, fade."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwtool.preview.camera import Camera
from hwtool.preview.frame import Frame, LightSource, Mesh, Surface
from hwtool.preview.render import render
from hwtool.preview.shading import light_vertices

from preview_scenes import quad_arrays

UP = np.array([[0.0, 0.0, 1.0]])


def _lit(light, *, surface=Surface(), color=(1.0, 1.0, 1.0), at=(0.0, 0.0, -10.0), ambient=(0.0, 0.0, 0.0)):
    """The lit colour of one vertex at `at` (eye at the origin) facing +Z."""
    return light_vertices(np.array([at]), UP, np.array(color), surface, [light] if light else [], ambient)[0]


def test_directional_light_follows_lambert():
    for angle in (0.0, 30.0, 60.0):
        d = (0.0, -math.sin(math.radians(angle)), -math.cos(math.radians(angle)))
        assert _lit(LightSource("directional", direction=d))[0] == pytest.approx(math.cos(math.radians(angle)),
                                                                                 abs=1e-6)
    assert _lit(LightSource("directional", direction=(0.0, 0.0, 1.0)))[0] == 0.0  # from behind: one-sided


def test_local_light_attenuates_with_distance():
    light = LightSource("local", position=(0.0, 0.0, 0.0), attenuation=(1.0, 0.1, 0.01))
    d = 10.0
    assert _lit(light)[0] == pytest.approx(1.0 / (1.0 + 0.1 * d + 0.01 * d * d), abs=1e-6)


def test_spot_light_cone_and_exponent():
    spot = LightSource("spot", position=(0.0, 0.0, 0.0), direction=(0.0, 0.0, -1.0), spot_cutoff=math.radians(20),
                       spot_exponent=2.0)
    on_axis = _lit(spot)[0]
    assert on_axis == pytest.approx(1.0, abs=1e-6)
    off = (math.tan(math.radians(10)) * 10.0, 0.0, -10.0)
    cos10 = math.cos(math.radians(10))
    assert _lit(spot, at=off)[0] == pytest.approx(cos10 ** 2 * cos10, abs=1e-6)  # spot^2 x lambert
    outside = (math.tan(math.radians(30)) * 10.0, 0.0, -10.0)
    assert _lit(spot, at=outside)[0] == 0.0


def test_material_terms_and_global_ambient():
    surface = Surface(specular=(1.0, 1.0, 1.0), shininess=10.0, emissive=(0.1, 0.0, 0.0),
                      ambient=(0.5, 0.5, 0.5), diffuse=(0.5, 0.5, 0.5))
    lit = _lit(LightSource("directional", direction=(0.0, 0.0, -1.0)), surface=surface, color=(0.4, 0.4, 0.4),
               ambient=(0.2, 0.2, 0.2))
    # emissive + ambient * Ka + N.L * Kd + (N.H)^s * Ks with the viewer straight in front: N.H = 1
    expected = 0.1 + 0.2 * 0.2 + 1.0 * 0.2 + 1.0
    assert lit[0] == pytest.approx(min(expected, 1.0)) and lit[1] == pytest.approx(min(0.2 * 0.2 + 0.2 + 1.0, 1.0))
    dim = _lit(LightSource("ambient", color=(0.5, 0.5, 0.5)), color=(0.4, 0.4, 0.4), surface=surface)
    assert dim[1] == pytest.approx(0.5 * 0.4 * 0.5)


def _flat(z, color, opacity, size=40.0):
    p, t = quad_arrays(size)
    return Mesh(positions=p + (0.0, 0.0, z), triangles=t, color=color, opacity=opacity, lit=False)


@pytest.mark.parametrize("order", [(0, 1), (1, 0)])
def test_transparent_geometry_is_blended_back_to_front_in_any_submission_order(order):
    layers = [_flat(-100.0, (1.0, 0.0, 0.0), 0.5), _flat(-50.0, (0.0, 0.0, 1.0), 0.5)]
    frame = Frame([layers[i] for i in order])
    frame.environment.background = (0.0, 0.0, 0.0)
    image = render(frame, Camera(eye=(0.0, 0.0, 0.0), near=1.0, far=1000.0), 16, 16).image
    # red behind, blue in front: 0.5 * blue + 0.5 * (0.5 * red)
    assert tuple(image[8, 8]) == (64, 0, 128)


def test_transparent_behind_opaque_is_hidden():
    frame = Frame([_flat(-50.0, (0.0, 1.0, 0.0), 1.0), _flat(-100.0, (1.0, 0.0, 0.0), 0.5)])
    frame.environment.background = (0.0, 0.0, 0.0)
    image = render(frame, Camera(eye=(0.0, 0.0, 0.0), near=1.0, far=1000.0), 16, 16).image
    assert tuple(image[8, 8]) == (0, 255, 0)


def test_supersampling_smooths_edges_and_keeps_interiors():
    p = np.array([[-30.0, -30.0, -100.0], [30.0, -20.0, -100.0], [0.0, 35.0, -100.0]])
    frame = Frame([Mesh(positions=p, triangles=np.array([[0, 1, 2]]), lit=False)])
    frame.environment.background = (0.0, 0.0, 0.0)
    cam = Camera(eye=(0.0, 0.0, 0.0), near=1.0, far=1000.0)
    hard = render(frame, cam, 48, 48, samples=1).image[..., 0]
    soft = render(frame, cam, 48, 48, samples=16).image[..., 0]
    assert set(np.unique(hard)) == {0, 255}
    partial = (soft > 0) & (soft < 255)
    assert partial.sum() > 40  # the edges
    assert (soft == 255).sum() > 0.8 * (hard == 255).sum()  # the interior stays solid
    assert abs(int(soft.astype(int).sum()) - int(hard.astype(int).sum())) < 0.05 * hard.astype(int).sum()  # area kept


def test_background_ramp_runs_from_down_to_up_and_fade_mixes_everything():
    frame = Frame([])
    frame.environment.background_ramp = ((0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0))
    cam = Camera(eye=(0.0, 0.0, 0.0), fov_y=90.0)
    image = render(frame, cam, 8, 32).image[..., 0].astype(int)
    column = image[:, 4]
    assert np.all(np.diff(column) < 0) and abs(int(column[16]) - 128) < 10  # horizon half-way
    frame.environment.fade = ((1.0, 0.0, 0.0), 0.25)
    faded = render(frame, cam, 8, 32).image.astype(int)
    assert np.allclose(faded[..., 0], np.round(0.75 * image + 0.25 * 255), atol=1)
    assert np.allclose(faded[..., 1], np.round(0.75 * image), atol=1)


def test_fog_is_per_pixel_even_across_one_huge_triangle_pair():
    from hwtool.preview.frame import DepthCue
    floor = np.array([[-5000.0, -100.0, 100.0], [5000.0, -100.0, 100.0], [5000.0, -100.0, -5000.0],
                      [-5000.0, -100.0, -5000.0]])
    frame = Frame([Mesh(positions=floor, triangles=np.array([[0, 1, 2], [0, 2, 3]]), lit=False)])
    frame.environment.background = (0.0, 0.0, 0.0)
    cue = DepthCue(front_distance=200.0, front_scale=1.0, rear_distance=1200.0, rear_scale=0.0)
    frame.environment.fog = cue
    cam = Camera(eye=(0.0, 0.0, 0.0), fov_y=60.0, near=1.0, far=6000.0)
    image = render(frame, cam, 32, 64).image[..., 0].astype(float) / 255.0
    rows = np.arange(33, 64)
    ndc_y = 1.0 - 2.0 * (rows + 0.5) / 64
    depth = 100.0 / (-ndc_y * np.tan(np.radians(30)))  # where the pixel's ray meets the floor
    assert np.allclose(image[rows, 16], cue.factor(depth), atol=1.5 / 255)


@pytest.mark.parametrize("mapping", [0, 1])
def test_background_texture_sphere_and_screen_mappings(mapping):
    from hwtool.preview.frame import TextureImage
    pixels = np.zeros((2, 2, 4), dtype=np.float32)
    pixels[0, :] = (0, 0, 1, 1)  # top row blue: up (sphere) / top of the window (screen)
    pixels[1, :] = (0, 1, 0, 1)  # bottom row green
    frame = Frame([])
    frame.environment.background_texture = (TextureImage(pixels), mapping)
    image = render(frame, Camera(eye=(0.0, 0.0, 0.0), fov_y=90.0), 8, 8).image
    assert tuple(image[0, 4]) == (0, 0, 255) and tuple(image[7, 4]) == (0, 255, 0)
