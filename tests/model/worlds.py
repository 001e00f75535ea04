"""Scenes the model tests build: one valid world using every kind, and small helpers."""

from __future__ import annotations

import math

from hwtool.model import (LOD, AvatarSoul, BackgroundRamp, BackgroundTexture, Clip, Collision, Colorer,
                          EnvironmentProximitySphere, Fade, Flags, Fog, GenOri, Geom, Group, HRoot, Instance,
                          Java, Light, Link, Material, Movie, Opacator, PPath, PRPath, Prototype,
                          ProximitySphere, RPath, Scaler, Scene, Sky, Sound, Text, Texture, TeleportTarget,
                          TLoop, quat)

PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 8
WAV = b"RIFF\0\0\0\0WAVE"
ANI_X = Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM
ANI_A = Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_ATTR
Q90 = quat.from_axis_angle((0, 1, 0), math.pi / 2)


def valid_world() -> Scene:
    """Every object kind, used the way the spec says: validates without any issue."""
    spin = RPath(name="spin", points=[(0, 0, 0, 0, 1), (0.5, *Q90), (1, 0, 1, 0, 0)], forward_time=4)
    slot = Geom(name="slot")
    proto = Prototype(name="P", children=[slot], parameters=[slot])
    root = HRoot(name="Root", position="0, 0, 0", children=[
        Material(index=1, diffuse=(0.8, 0.2, 0.2)),
        Texture(index=1, image=PNG),
        Group(name="env", children=[
            EnvironmentProximitySphere(radius=5000), Light(number=0, light_type="spot", angle=0.5, exponent=10),
            Sky(color=(0.2, 0.3, 0.8)), BackgroundRamp(), BackgroundTexture(texture_index=1), Fog(), Clip(),
            Fade()]),
        Group(name="spin", flags=ANI_X | Flags.DYNAMIC_TRANSFORM, transform=GenOri(translation=(0, 10, 0)),
              children=[spin, Geom(name="arm", material_index=1, texture_index=1)]),
        Group(name="blink", flags=ANI_A, children=[Colorer(points=[(0, 1, 0, 0), (1, 0, 0, 1)]), Geom()]),
        Group(name="fade", flags=ANI_A, children=[Opacator(points=[(0, 1), (1, 0)]), Text(text="hi")]),
        Group(name="move", flags=ANI_X, children=[PPath(points=[(0, 0, 0, 0), (1, 10, 0, 0)])]),
        Group(name="fly", flags=ANI_X, children=[PRPath(points=[(0, 0, 0, 0, 0, 0, 0, 1), (1, 1, 2, 3, *Q90)])]),
        Group(name="grow", flags=ANI_X, children=[Scaler(points=[(0, 1), (0.5, 2), (1, 1)])]),
        Group(name="switch", flags=Flags.ELE_ANI_PRESENT, children=[TLoop(), Geom(), Geom()]),
        Group(name="lod", flags=Flags.ELE_ANI_PRESENT | Flags.CULL_SEP,
              children=[LOD(distances=[1000, 100]), Geom(), Geom()]),
        Group(name="movie", flags=Flags.ELE_ANI_PRESENT, children=[Movie(frames=[PNG, PNG])]),
        Group(name="sound", flags=Flags.ELE_ANI_PRESENT, children=[Sound(audio=WAV)]),
        AvatarSoul(), TeleportTarget(center="feet"), ProximitySphere(radius=50),
        Link(uri="tiles/next.hwb", radius=1e5),
        Java(routine="door", source="void door(int obj1) { HSJSetAniT0(obj1, 0.0, 1); }", arguments=[spin]),
        Collision(),
        proto,
        Instance(flags=Flags.INSTANCE, prototype=proto, children=[Geom(color=(0, 1, 0))]),
    ])
    return Scene([root])


def find(scene: Scene, name: str):
    """The first node called `name` (iterative)."""
    stack = list(scene.roots)
    while stack:
        node = stack.pop()
        if node.name == name:
            return node
        stack.extend(reversed(getattr(node, "children", [])))
    raise KeyError(name)


def one_root(*children, **kwargs) -> Scene:
    return Scene([HRoot(name="Root", children=list(children), **kwargs)])
