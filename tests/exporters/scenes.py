"""Canonical tiny HoloWeb scenes for the exporter tests, built by hand through the model API."""

from __future__ import annotations

import io
import math

import numpy as np

from hwtool.compress.encoder import encode_mesh
from hwtool.model import (LOD, AvatarSoul, Colorer, Flags, GenOri, Geom, Group, HRoot, Instance, Light, LightType,
                          Material, Opacator, PPath, Prototype, RPath, Scaler, Scene, TeleportTarget, Texture, TLoop,
                          Waveform)


def geom(positions, triangles, *, name, normals=None, texcoords=None, colors=None, **fields) -> Geom:
    """A Geom from a mesh, by the encoder contract: the transform undoes the normalization."""
    enc = encode_mesh(np.asarray(positions, float), np.asarray(triangles), normals=normals,
                      texcoords=texcoords, colors=colors)
    return Geom(name=name, transform=GenOri(translation=tuple(enc.center), scale=enc.scale),
                geometry=enc.geometry, **fields)


def box(size=10.0):
    """A cube with split vertices per face (hard normals), centred on the origin."""
    positions, normals, triangles = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u, v = np.roll(np.eye(3), 1, axis=0)[axis], np.roll(np.eye(3), 2, axis=0)[axis]
            if sign < 0:
                u, v = v, u
            base = len(positions)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                positions.append(size / 2 * (n + a * u + b * v))
                normals.append(n)
            triangles += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(positions), np.array(triangles), np.array(normals)


def sphere(radius=20.0, rings=16, segments=24):
    """A UV sphere with smooth normals."""
    positions, triangles = [], []
    for i in range(rings + 1):
        theta = math.pi * i / rings
        for j in range(segments + 1):
            phi = 2 * math.pi * j / segments
            positions.append((math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)))
    w = segments + 1
    for i in range(rings):
        for j in range(segments):
            a, b, c, d = i * w + j, i * w + j + 1, (i + 1) * w + j, (i + 1) * w + j + 1
            if i > 0:
                triangles.append((a, b, c))
            if i < rings - 1:
                triangles.append((b, d, c))
    p = np.round(np.array(positions), 12) + 0.0   # exact duplicates at the poles and the seam
    return p * radius, np.array(triangles), p


def checker_png() -> bytes:
    from PIL import Image

    image = Image.new("RGB", (4, 4))
    for y in range(4):
        for x in range(4):
            image.putpixel((x, y), (255, 255, 255) if (x + y) % 2 else (200, 30, 30))
    out = io.BytesIO()
    image.save(out, format="PNG")
    return out.getvalue()


def showcase() -> Scene:
    """Every feature the exporters map: animation, instancing, LOD, TLoop, lights, cameras, materials."""
    bp, bt, bn = box()
    sp, st, sn = sphere()
    proto = Prototype(name="box_proto", children=[geom(bp, bt, normals=bn, name="box", material_index=1,
                                                        color=(0.2, 0.4, 0.9))])
    spin = RPath(name="spin", forward_time=2.0, points=(
        (0.0, 0.0, 0.0, 0.0, 1.0), (0.5, 0.0, 1.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0, -1.0)))
    spinner = Group(name="spinner", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM,
                    transform=GenOri(translation=(100.0, 0.0, 0.0)),
                    children=[spin, geom(sp, st, normals=sn, name="ball", material_index=1, color=(0.9, 0.1, 0.1))])
    slide = PPath(name="slide", forward_time=3.0, waveform=Waveform.ONE_SHOT_FORWARD, points=(
        (0.0, 0.0, 0.0, 0.0), (0.25, 50.0, 0.0, 0.0), (1.0, 50.0, 80.0, -20.0)))
    mover = Group(name="mover", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM,
                  transform=GenOri.from_axis_angle((0, 1, 0), 0.3, translation=(-50.0, 0.0, 0.0), scale=2.0),
                  children=[slide, Instance(name="box_a", prototype=proto)])
    pulse = Scaler(name="pulse", forward_time=1.0, backward_time=1.0, waveform=Waveform.LOOP_FORWARD_BACKWARD,
                   points=((0.0, 1.0), (1.0, 1.5)))
    scaled = Group(name="scaled", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM,
                   transform=GenOri(translation=(0.0, 60.0, 0.0)),
                   children=[pulse, Instance(name="box_b", prototype=proto,
                                             transform=GenOri(translation=(0.0, 5.0, 0.0)))])
    quad = geom([(-10, -10, 0), (10, -10, 0), (10, 10, 0), (-10, 10, 0)], [(0, 1, 2), (0, 2, 3)],
                texcoords=np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float), name="quad", texture_index=1)
    textured = Group(name="textured", transform=GenOri(translation=(0.0, -60.0, 0.0)), children=[quad])
    coarse = geom(bp, bt, normals=bn, name="detail.coarse")
    fine = geom(sp, st, normals=sn, name="detail.fine")
    lod = Group(name="detail", flags=Flags.ELE_ANI_PRESENT, transform=GenOri(translation=(0.0, 0.0, -100.0)),
                children=[LOD(name="detail.lod", distances=(5000.0, 800.0, 0.0)), coarse, fine])
    frames = Group(name="frames", flags=Flags.ELE_ANI_PRESENT, transform=GenOri(translation=(60.0, 60.0, 0.0)),
                   children=[TLoop(name="flip", forward_time=1.0),
                             geom(bp, bt, normals=bn, name="frame0"),
                             geom(sp * 0.2, st, normals=sn, name="frame1")])
    glow = Group(name="glow", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_ATTR,
                 transform=GenOri(translation=(-60.0, 60.0, 0.0)), children=[
                     Colorer(name="glow colorer", forward_time=1.5, waveform=Waveform.LOOP_FORWARD_BACKWARD,
                             backward_time=1.5, points=((0.0, 1.0, 0.0, 0.0), (1.0, 0.0, 0.0, 1.0))),
                     Group(name="glow fade", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_ATTR, children=[
                         Opacator(name="fade", forward_time=3.0, waveform=Waveform.ONE_SHOT_FORWARD,
                                  points=((0.0, 1.0), (1.0, 0.25))),
                         geom(sp * 0.3, st, normals=sn, name="glowball")])])
    lights = Group(name="lights", children=[
        Light(name="sun", light_type=LightType.DIRECTIONAL, color=(1.0, 0.9, 0.8),
              transform=GenOri.from_axis_angle((1, 0, 0), -0.8)),
        Light(name="spot", light_type=LightType.SPOT, angle=0.5, exponent=32.0, number=1,
              transform=GenOri(translation=(0.0, 200.0, 0.0))),
        Light(name="fill", light_type=LightType.AMBIENT, color=(0.2, 0.2, 0.2), number=2)])
    view = GenOri.from_axis_angle((0, 1, 0), 0.2, translation=(0.0, 50.0, 500.0))
    root = HRoot(name="showcase", children=[
        Material(name="plastic", index=1, ambient=(1, 1, 1), diffuse=(1, 1, 1), specular=(0.3, 0.3, 0.3),
                 shininess=20.0),
        Texture(name="checker", index=1, image=checker_png()),
        proto, spinner, mover, scaled, textured, lod, frames, glow, lights,
        TeleportTarget(name="camera", transform=view), AvatarSoul(name="camera", transform=view)])
    return Scene([root])


def forest() -> Scene:
    """One Prototype drawn by many still Instances (GPU instancing) beside uses that must stay nodes."""
    bp, bt, bn = box(4.0)
    proto = Prototype(name="tree", children=[geom(bp, bt, normals=bn, name="trunk", color=(0.4, 0.3, 0.1))])
    rng = np.random.default_rng(7)

    def placed(k):
        axis = rng.normal(size=3)
        return Instance(name="tree", prototype=proto, transform=GenOri.from_axis_angle(
            axis / np.linalg.norm(axis), float(rng.uniform(0, 3)),
            translation=tuple(rng.uniform(-50, 50, 3)), scale=float(rng.uniform(0.5, 2.0))))

    walk = PPath(name="walk", forward_time=2.0, points=((0.0, 0.0, 0.0, 0.0), (1.0, 30.0, 0.0, 0.0)))
    grove = Group(name="grove", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM,
                  transform=GenOri(translation=(0.0, 0.0, -200.0), scale=1.5),
                  children=[walk] + [placed(k) for k in range(6)])
    sp, st, sn = sphere(5.0, 6, 8)
    park = Group(name="park", transform=GenOri(translation=(150.0, 0.0, 0.0)),
                 children=[geom(sp, st, normals=sn, name="fountain"), placed(0), placed(1), placed(2)])
    named = Group(name="named", transform=GenOri(translation=(-150.0, 0.0, 0.0)), children=[
        Instance(name="oak_a", prototype=proto, transform=GenOri(translation=(10.0, 0.0, 0.0))),
        Instance(name="oak_b", prototype=proto, transform=GenOri(translation=(-10.0, 0.0, 0.0)))])
    single = Group(name="single", transform=GenOri(translation=(0.0, 100.0, 0.0)), children=[placed(0)])
    sway = RPath(name="sway", forward_time=1.0, points=((0.0, 0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.6, 0.0, 0.8)))
    swaying = Group(name="swaying", transform=GenOri(translation=(0.0, -100.0, 0.0)), children=[
        Group(name="swaying#0", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM, children=[sway, placed(0)]),
        placed(1)])
    root = HRoot(name="forest", children=[proto, grove, park, named, single, swaying])
    return Scene([root])
