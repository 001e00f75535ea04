"""The world of docs/images/valley.png: a HoloWeb scene built in Python, then previewed.

    python docs/images/make_valley.py && \
        hwtool preview valley.hwb -o docs/images/valley.png --camera overlook --size 480x270 --samples 9 --fov 50

An HRoot one light year out; an EnvironmentProximitySphere scoping a Sky (background and
fog colour), depth-cue Fog and two Lights; shiny spheres receding into the fog; a Text label;
the TeleportTarget the picture is taken from.
"""

import numpy as np, trimesh
from hwtool.api import write_scene
from hwtool.compress.geom import make_geom
from hwtool.model import (EnvironmentProximitySphere, Fog, GenOri, Group, HRoot, Light, LightType, Material,
                          Scene, Sky, TeleportTarget, Text, TextAlign)

ball = trimesh.creation.icosphere(subdivisions=4, radius=40)
floor = trimesh.creation.box((3000, 2, 6000))
balls = [Group(transform=GenOri(translation=(x, 40, -z)),
               children=[make_geom(ball.vertices, ball.faces, normals=ball.vertex_normals, name=f"ball{i}",
                                   color=c, material_index=1)])
         for i, (x, z, c) in enumerate([(-150, 0, (0.9, 0.3, 0.2)), (120, 250, (0.2, 0.6, 0.9)),
                                         (-60, 600, (0.9, 0.8, 0.2)), (200, 1000, (0.3, 0.8, 0.4)),
                                         (-220, 1500, (0.8, 0.4, 0.9))])]
env = Group(name="valley", children=[
    EnvironmentProximitySphere(radius=1e5),
    Sky(color=(0.62, 0.72, 0.85)),
    Fog(front_distance=300.0, front_scale=1.0, rear_distance=2200.0, rear_scale=0.0),
    Light(number=0, light_type=LightType.DIRECTIONAL, color=(1.0, 0.95, 0.85),
          transform=GenOri.from_axis_angle((1, 0.6, 0), -0.9)),
    Light(number=1, light_type=LightType.AMBIENT, color=(0.25, 0.28, 0.35))])
label = Text(text="HoloWeb", height=60.0, align=TextAlign.CENTER, color=(1.0, 1.0, 1.0),
             transform=GenOri(translation=(0, 150, -300)))
eye = TeleportTarget(name="overlook", transform=GenOri.from_axis_angle((1, 0, 0), -0.12, translation=(0, 120, 350)))
world = Scene([HRoot(name="World", position="1 ly, 0, 0", children=[
    Material(index=1, specular=(0.6, 0.6, 0.6), shininess=30.0), env,
    Group(transform=GenOri(translation=(0, -1, -2000)), children=[make_geom(floor.vertices, floor.faces, name="floor",
                                                                           color=(0.45, 0.55, 0.4))]),
    *balls, label, eye])])
write_scene(world, "valley.hwb")
