"""Environment aspects chosen by the spheres containing the viewer (spec 8.3-8.8)."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.model import (Clip, EnvironmentProximitySphere, Fog, GenOri, Group, Light, LightType, Sky)
from hwtool.model.enums import DistancePolicy, World
from hwtool.preview.camera import NOMINAL_SCREEN_DISTANCE, Camera
from hwtool.preview.environment import HEADLIGHT
from hwtool.preview.evaluate import Evaluator
from hwtool.preview.frame import DEFAULT_BACKGROUND
from hwtool.preview.render import render
from hwtool.preview.session import with_clip_distances

from preview_scenes import geom, quad_arrays, world


def _scoped(radius, *aspects, name="", center=(0.0, 0.0, 0.0), inner=None):
    children = [EnvironmentProximitySphere(radius=radius, transform=GenOri(translation=center)), *aspects]
    if inner is not None:
        children.append(inner)
    return Group(name=name, children=children)


def _env(scene, eye, scale=1.0):
    return Evaluator(scene).frame(0.0, Camera(eye=eye, scale=scale)).environment


@pytest.fixture
def nested():
    inner = _scoped(100.0, Sky(name="inner_sky", color=(0, 0, 1)), name="inner", center=(500, 0, 0))
    outer = _scoped(1000.0, Sky(name="outer_sky", color=(1, 0, 0)),
                    Light(name="outer_light", number=1, light_type=LightType.LOCAL, color=(0, 1, 0)),
                    name="outer", inner=inner)
    return world(outer)


def test_innermost_sphere_wins_per_attribute(nested):
    env = _env(nested, (500.0, 0.0, 50.0))  # inside both
    assert env.background == pytest.approx((0, 0, 1))
    assert env.sources["sky"].endswith("inner_sky")
    # the inner sphere defines no light 1: the outer one's stays active, the headlight is light 0
    assert [l.number for l in env.lights] == [0, 1]
    assert env.lights[0] is HEADLIGHT and env.lights[1].color == pytest.approx((0, 1, 0))


def test_only_the_outer_sphere_contains_the_viewer(nested):
    env = _env(nested, (0.0, 0.0, 0.0))
    assert env.background == pytest.approx((1, 0, 0))


def test_outside_every_sphere_the_browser_defaults_hold(nested):
    env = _env(nested, (5000.0, 0.0, 0.0))
    assert env.background == DEFAULT_BACKGROUND and env.lights == [HEADLIGHT] and env.fog is None


def test_aspects_outside_any_sphere_are_never_active():
    env = _env(world(Sky(color=(1, 1, 1)), Light(number=0, color=(1, 0, 0))), (0.0, 0.0, 0.0))
    assert env.background == DEFAULT_BACKGROUND and env.lights == [HEADLIGHT]


def test_disabled_light_turns_its_number_off():
    env = _env(world(_scoped(100.0, Light(number=0, enabled=False))), (0.0, 0.0, 0.0))
    assert env.lights == []


def test_light_frame_attenuation_and_spot_from_the_handle():
    spot = Light(number=2, light_type=LightType.SPOT, angle=0.3, exponent=4.0, attenuation1=0.5,
                 attenuation2=0.25, transform=GenOri(translation=(10, 20, 30)))
    scaled = Group(transform=GenOri(scale=2.0), children=[spot])
    env = _env(world(_scoped(1000.0, scaled)), (0.0, 0.0, 0.0))
    light = [l for l in env.lights if l.number == 2][0]
    assert light.kind == "spot" and light.position == pytest.approx((20, 40, 60))
    assert light.direction == pytest.approx((0, 0, -1))
    # distances in the light's parent's units: d_parent = d_world / 2
    assert light.attenuation == pytest.approx((1.0, 0.25, 0.0625))
    assert light.spot_cutoff == pytest.approx(0.3) and light.spot_exponent == 4.0


def test_fog_and_clip_distances_follow_policy_and_world():
    fog = Fog(front_policy=DistancePolicy.FROM_EYE, front_world=World.PHYSICAL, front_distance=100.0,
              front_scale=1.0, rear_policy=DistancePolicy.FROM_SCREEN, rear_world=World.VIRTUAL,
              rear_distance=1000.0, rear_scale=0.25)
    clip = Clip(front_world=World.PHYSICAL, front_distance=10.0, rear_world=World.VIRTUAL, rear_distance=5000.0)
    env = _env(world(_scoped(1e6, fog, clip)), (0.0, 0.0, 0.0), scale=3.0)
    assert env.fog.front_distance == pytest.approx(300.0)  # physical x viewer scale
    assert env.fog.rear_distance == pytest.approx(1000.0 + 3.0 * NOMINAL_SCREEN_DISTANCE)
    assert env.fog.front_scale == 1.0 and env.fog.rear_scale == 0.25
    assert env.clip == pytest.approx((30.0, 5000.0))


def _two_quads_scene(*aspects):
    near_quad = Group(transform=GenOri(translation=(-20, 0, -100)), children=[geom(quad_arrays(20.0), name="near")])
    far_quad = Group(transform=GenOri(translation=(20, 0, -2000)), children=[geom(quad_arrays(400.0), name="far")])
    return world(_scoped(1e5, Sky(color=(0, 0, 0)), Light(number=0, light_type=LightType.AMBIENT), *aspects),
                 near_quad, far_quad)


def _picture(scene):
    ev = Evaluator(scene)
    camera = Camera(eye=(0.0, 0.0, 0.0), fov_y=40.0)
    frame = ev.frame(0.0, camera)
    return render(frame, with_clip_distances(camera, frame, 64 / 48), 64, 48).image


def test_fog_fades_far_geometry_to_the_sky_colour_and_clip_removes_it():
    clear = _picture(_two_quads_scene())
    fogged = _picture(_two_quads_scene(Fog(front_distance=500.0, front_scale=1.0, rear_distance=1500.0,
                                           rear_scale=0.0)))
    clipped = _picture(_two_quads_scene(Clip(front_world=World.VIRTUAL, front_distance=1.0,
                                             rear_distance=1000.0)))
    near_px, far_px = (24, 19), (24, 34)  # (row, column)
    assert clear[near_px].min() > 200 and clear[far_px].min() > 200   # ambient-lit white quads
    assert fogged[near_px].min() > 200 and fogged[far_px].max() == 0  # far one fully fogged to black sky
    assert clipped[near_px].min() > 200 and clipped[far_px].max() == 0
    assert np.array_equal(fogged, clipped)
