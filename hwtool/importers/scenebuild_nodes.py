"""HoloWeb node construction for `scenebuild`: the one place that knows the model's fields.

Each function makes one kind of node from importer-neutral data (numpy
arrays, `Source*` dataclasses).  Geometry encoding is the single call
`geoms()` -> `hwtool.compress.encoder.encode_frames` (`geom()`: one frame).
"""

from __future__ import annotations

import math

import numpy as np

from ..diagnostics import Diagnostics
from ..model import (LOD, AvatarCenter, AvatarSoul, Colorer, EnvironmentProximitySphere, Flags, Fog,
                     GenOri, Geom, Group, HRoot, Instance, Light, LightType, Material, Opacator, PPath,
                     PRPath, Prototype, RPath, Scaler, Scene, Sky, TeleportTarget, Texture, TextureFilter,
                     TextureWrap, TLoop, Waveform)
from ..model import quat as _quat
from ..options import ConvertOptions
from .scenebuild_source import SourceCamera, SourceLight, SourceMaterial, SourcePrimitive, SourceTexture

MAX_INDEX = 255  # Geom material/texture indices are 8-bit; 0 means none (spec 6.4.3)
OPERATOR_KINDS = {"ppath": PPath, "rpath": RPath, "prpath": PRPath, "scaler": Scaler,
                  "colorer": Colorer, "opacator": Opacator}


IDENTITY = GenOri()
"""The transform of a group that only holds (frames, operators, levels): one frozen value for all."""


def gen_ori(translation, rotation3: np.ndarray, scale: float) -> GenOri:
    """A GenOri from a translation, a proper 3x3 rotation and a uniform scale (spec 4.2)."""
    q = _quat.canonical_sign(_quat.from_matrix3(np.asarray(rotation3, dtype=np.float64).tolist()))
    return GenOri(tuple(float(v) for v in translation), q, float(scale))


def group(name: str, transform: GenOri, extras=None, children=None) -> Group:
    """A plain Group (spec 6.4.2); source extras have no HoloWeb place and are not stored."""
    return Group(name=name or "", transform=transform, children=list(children or []))


def scene(name: str, children: list, extras=None) -> Scene:
    """One HRoot at the origin holding everything (spec 6.4.1)."""
    return Scene([HRoot(name=name or "", children=children)])


def prototype(name: str, children: list, center, radius: float) -> Prototype:
    """A Prototype whose sphere of influence (translation, scale) encloses every use (spec 3.1, 9.1)."""
    return Prototype(name=name or "", transform=GenOri(tuple(float(v) for v in center), (0, 0, 0, 1),
                                                       float(radius)), children=children)


def instance(name: str, proto: Prototype) -> Instance:
    """An Instance of `proto` at its parent's frame (spec 6.4 INSTANCE, 9.1)."""
    return Instance(name=name or "", flags=Flags.INSTANCE, prototype=proto)


def attach_operator(target: Group, op, *, xform: bool, attribute: bool | None = None) -> None:
    """Make `op` the first child of `target` and set the ELE_ANI_* flags (spec 6.4, 7.1)."""
    target.children.insert(0, op)
    flags = Flags.ELE_ANI_PRESENT
    if xform:
        flags |= Flags.ELE_ANI_XFORM
    elif attribute is None or attribute:
        flags |= Flags.ELE_ANI_ATTR
    target.flags = Flags(target.flags | flags)


def _timing(length: float, loop: bool) -> dict:
    return {"forward_time": float(length), "backward_time": 0.0, "forward_wait": 0.0,
            "backward_wait": 0.0,
            "waveform": Waveform.LOOP_FORWARD if loop else Waveform.ONE_SHOT_FORWARD}


def operator(kind: str, alphas: np.ndarray, values: np.ndarray, length: float, loop: bool, *,
             name: str = ""):
    """A spline operator (spec 7.2-7.9) from alphas (K,) and values (K, D); alpha runs 0 -> 1."""
    alphas = np.asarray(alphas, dtype=np.float64).copy()
    values = np.asarray(values, dtype=np.float64).reshape(len(alphas), -1)
    alphas = np.clip(alphas, 0.0, 1.0)
    if alphas[0] > 0.0:
        alphas = np.concatenate([[0.0], alphas])
        values = np.concatenate([values[:1], values])
    if alphas[-1] < 1.0:
        alphas = np.concatenate([alphas, [1.0]])
        values = np.concatenate([values, values[-1:]])
    alphas[0], alphas[-1] = 0.0, 1.0
    points = tuple((float(a), *(float(v) for v in row)) for a, row in zip(alphas, values))
    return OPERATOR_KINDS[kind](name=name, points=points, **_timing(length, loop))


def tloop(name: str, length: float, loop: bool) -> TLoop:
    """A TLoop cycling the frames of its group over the clip (spec 7.10)."""
    return TLoop(name=name, **_timing(length, loop))


def lod(name: str, distances: list[float]) -> LOD:
    """An LOD operator with decreasing switch distances (spec 7.13)."""
    return LOD(name=name, distances=tuple(float(d) for d in distances))


def geom(prim: SourcePrimitive, name: str, materials: list[SourceMaterial], options: ConvertOptions,
         material_index: int, texture_index: int, texcoord_bits: int = 12, walk_positions=None) -> Geom:
    """Encode one primitive through the codec (spec 12) into a Geom with its base color;
    `texcoord_bits`: bits per unit of the stream's texture coordinates; `walk_positions`:
    what orders the mesh builder (`encode_mesh`), shared by the frames of a baked animation."""
    return geoms([prim], name, materials, options, material_index, texture_index, texcoord_bits,
                 walk_positions)[0]


def geoms(frames: list[SourcePrimitive], name: str, materials: list[SourceMaterial],
          options: ConvertOptions, material_index: int, texture_index: int, texcoord_bits: int = 12,
          walk_positions=None) -> list[Geom]:
    """`geom` of each frame of a baked animation: one primitive posed differently (only
    positions and normals change; the first frame gives the rest), encoded together by
    `encode_frames`, which shares the frames' common work (spec 7.10, 12)."""
    from ..compress.encoder import encode_frames
    from ..compress.geom import geom_of
    prim = frames[0]
    color, opacity = (1.0, 1.0, 1.0), 1.0
    mat = materials[prim.material] if prim.material is not None and prim.material < len(materials) else None
    if mat is not None:
        color = tuple(float(c) for c in mat.base_color[:3])
        if mat.alpha_mode == "BLEND":
            opacity = float(mat.base_color[3])
    colors = prim.colors
    if colors is not None and colors.shape[1] == 4 and not (mat is not None and mat.alpha_mode == "BLEND"):
        colors = colors[:, :3]
    if colors is not None and mat is not None:
        # glTF multiplies COLOR_0 by the base color factor; HoloWeb vertex colors replace it
        factor = np.asarray(mat.base_color[:colors.shape[1]], dtype=np.float64)
        colors = np.asarray(colors, dtype=np.float64) * factor
    texcoords = prim.texcoords if texture_index else None
    if texcoords is not None:
        colors = None  # a stream carries colors or texture coordinates (scenebuild warns)
    normals = None if prim.normals is None else [p.normals for p in frames]
    encoded = encode_frames([p.positions for p in frames], prim.triangles, normals=normals, colors=colors,
                            texcoords=texcoords, lines=prim.lines, points=prim.points,
                            position_bits=options.position_bits, normal_bits=options.normal_bits,
                            color_bits=options.color_bits, texcoord_bits=texcoord_bits,
                            walk_positions=walk_positions)
    texture_index = texture_index if texcoords is not None else 0
    return [geom_of(e, name=name, color=color, opacity=opacity, material_index=material_index,
                    texture_index=texture_index) for e in encoded]


def material(mat: SourceMaterial, index: int) -> Material:
    """A metallic-roughness material as an OpenGL-style Material (spec 9.1, 13).

    The Geom color carries the base color, which ambient/diffuse (grey)
    multiply.  An OpenGL light model has no environment light, and a metal
    lit only by lamps is its specular highlight and black elsewhere; under an
    even environment it shows about its F0, the base color.  So metals keep
    0.6 of the base color as diffuse: diffuse = base x (1 - metallic) +
    0.6 base x metallic, i.e. the grey 1 - 0.4 metallic.  Specular is F0 =
    mix(0.04, base, metallic), shininess the Blinn-Phong exponent
    2 / roughness^4 - 2 clamped to 0..128, and the specular color is scaled
    by the normalized Blinn-Phong peak (shininess + 8) / (8 pi), capped at 1,
    so rough surfaces get a faint broad highlight instead of a bright one
    over the whole lit side.  Emissive as given.  Unlit materials keep only
    emissive = base color.  The exporters invert this (`exporters/pbr.py`).
    """
    base = np.clip(np.asarray(mat.base_color[:3], dtype=np.float64), 0, 1)
    emissive = tuple(float(v) for v in np.clip(mat.emissive, 0, 1))
    if mat.unlit:
        return Material(name=mat.name, index=index, ambient=(0, 0, 0), diffuse=(0, 0, 0),
                        specular=(0, 0, 0), emissive=tuple(float(v) for v in base), shininess=0.0)
    metallic = float(np.clip(mat.metallic, 0, 1))
    rough = float(np.clip(mat.roughness, 0, 1))
    d = 1.0 - 0.4 * metallic
    f0 = 0.04 * (1 - metallic) + base * metallic
    alpha = max(rough * rough, 1e-3)
    shininess = float(np.clip(2.0 / (alpha * alpha) - 2.0, 0.0, 128.0))
    spec = f0 * min(1.0, (shininess + 8.0) / (8.0 * math.pi))
    return Material(name=mat.name, index=index, ambient=(d, d, d), diffuse=(d, d, d),
                    specular=tuple(float(v) for v in spec), emissive=emissive, shininess=shininess)


def texture(tex: SourceTexture, index: int, scale: tuple[float, float] = (1.0, 1.0)) -> Texture:
    """A Texture holding the image file's original bytes, its sampling and the scale of
    its stream texture coordinates (spec 9.1)."""
    wrap = {"repeat": TextureWrap.REPEAT, "clamp": TextureWrap.CLAMP, "mirror": TextureWrap.MIRROR}
    filters = {"nearest": TextureFilter.NEAREST, "linear": TextureFilter.LINEAR,
               "mipmap": TextureFilter.MIPMAP}
    return Texture(name=tex.name, index=index, image=bytes(tex.data),
                   wrap_s=wrap.get(tex.wrap_s, TextureWrap.REPEAT),
                   wrap_t=wrap.get(tex.wrap_t, TextureWrap.REPEAT),
                   filter=filters.get(tex.filter, TextureFilter.MIPMAP),
                   scale_s=float(scale[0]), scale_t=float(scale[1]))


def materials_and_textures(materials: list[SourceMaterial], textures: list[SourceTexture],
                           diag: Diagnostics, texture_scales: list[tuple[float, float]] | None = None
                           ) -> tuple[list, list[int], list[int]]:
    """Material and Texture nodes (indices 1..255) and the index of each source item (0 = none);
    `texture_scales` (per texture) are the Textures' texture coordinate scales."""
    nodes, mat_index, tex_index = [], [], []
    for i, tex in enumerate(textures):
        if i >= MAX_INDEX:
            diag.warn("HW-W-TOO-MANY-TEXTURES", f"texture '{tex.name or i}' dropped: HoloWeb texture "
                      f"indices are 8-bit (1-{MAX_INDEX})")
            tex_index.append(0)
            continue
        nodes.append(texture(tex, i + 1, texture_scales[i] if texture_scales else (1.0, 1.0)))
        tex_index.append(i + 1)
    for i, mat in enumerate(materials):
        if i >= MAX_INDEX:
            diag.warn("HW-W-TOO-MANY-MATERIALS", f"material '{mat.name or i}' uses the default "
                      f"material: HoloWeb material indices are 8-bit (1-{MAX_INDEX})")
            mat_index.append(0)
            continue
        nodes.append(material(mat, i + 1))
        mat_index.append(i + 1)
    return nodes, mat_index, tex_index


def light(src: SourceLight, number: int, unit_cm: float, parent_scale: float) -> Light:
    """A Light aspect (spec 8.4) for a punctual light.

    Color = light color times min(intensity, 1).  Point and spot lights fall
    off with the inverse square law of glTF: attenuation2 = 1 / intensity
    per square source unit, in the light's parent's units.  `angle` is the
    outer cone half-angle; the inner cone sets the spot exponent (0 for a
    hard edge).
    """
    kind = {"directional": LightType.DIRECTIONAL, "point": LightType.LOCAL, "spot": LightType.SPOT,
            "ambient": LightType.AMBIENT}.get(src.kind, LightType.LOCAL)
    color = tuple(float(c) * min(float(src.intensity), 1.0) for c in src.color)
    att2 = 0.0
    if kind in (LightType.LOCAL, LightType.SPOT) and src.intensity > 0:
        unit = unit_cm / max(parent_scale, 1e-300)  # parent units per source unit
        att2 = 1.0 / (float(src.intensity) * unit * unit)
    angle = float(np.clip(src.outer_cone, 0.0, math.pi / 2)) if kind == LightType.SPOT else math.pi / 4
    exponent = 0.0
    if kind == LightType.SPOT and src.outer_cone > 0 and src.inner_cone < 0.99 * src.outer_cone:
        exponent = float(np.clip(128.0 * (1.0 - src.inner_cone / src.outer_cone) ** 2, 0.0, 128.0))
    return Light(name=src.name, light_type=kind, angle=angle, attenuation1=0.0, attenuation2=att2,
                 exponent=exponent, number=number, color=color, enabled=bool(src.enabled))


def sky(color) -> Sky:
    """The background color (spec 8.5)."""
    return Sky(name="background", color=tuple(float(c) for c in color[:3]))


def fog(near: float, far: float) -> Fog:
    """Linear depth cueing from `near` (no fog) to `far` (fully fogged), vworld units (spec 8.6)."""
    return Fog(name="fog", front_distance=float(near), front_scale=1.0, rear_distance=float(far),
               rear_scale=0.0)


def environment(center, radius: float, aspects: list, content: list) -> Group:
    """A group whose first child is an EnvironmentProximitySphere enclosing the scene (spec 8.8)."""
    eps = EnvironmentProximitySphere(name="environment", radius=float(radius),
                                     transform=GenOri(tuple(float(v) for v in center)))
    return Group(name="environment", children=[eps, *aspects, *content])


def teleport_target(cam: SourceCamera, transform: GenOri) -> TeleportTarget:
    """A TeleportTarget at a camera, centred on the eyes (spec 8.2)."""
    return TeleportTarget(name=cam.name, transform=transform, center=AvatarCenter.HEAD)


def avatar_soul(cam: SourceCamera, transform: GenOri) -> AvatarSoul:
    """The AvatarSoul the viewer starts in: the first camera (spec 8.1)."""
    return AvatarSoul(name=cam.name, transform=transform, center=AvatarCenter.HEAD)
