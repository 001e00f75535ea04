"""What an importer hands to `scenebuild`: a format-neutral description of the source scene.

An importer (glTF, OBJ, USD) fills these plain dataclasses in the source's own
units, axes and conventions (a node's local 4x4 matrix, keyframe tracks with
their source interpolation, meshes as numpy arrays) and calls
`scenebuild.build_scene`.  All HoloWeb mapping rules -- units, up axis,
gen_ori, baking of non-uniform scale, prototypes, operators, lights, cameras,
the environment sphere -- live in `scenebuild`, once, for every format.

Conventions (the glTF ones, which USD and OBJ importers convert to):
matrices are 4x4 float64 for column vectors (``M @ [x, y, z, 1]``);
quaternions are (x, y, z, w); colors are linear RGB(A) in 0..1; triangles
are counter-clockwise front faces; cameras and spot/directional lights look
down their local -Z with +Y up; times are seconds.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .scenebuild_tracks import Track


@dataclasses.dataclass(eq=False)
class SourcePrimitive:
    """One drawable piece of a mesh with one material and one kind of primitive.

    Exactly one of `triangles` (T, 3), `lines` (L, 2) or `points` (P,) is set;
    they index `positions` (N, 3).  Per-vertex `normals` (N, 3), `colors`
    (N, 3 or 4), `texcoords` (N, 2) are optional.  `material` indexes
    `SourceScene.materials`; `tracks` are ``color``/``opacity`` tracks of this
    primitive (become a Colorer/Opacator around its Geom).  `name`: the Geom's
    name when set (a prototype gathering several source meshes keeps theirs),
    else the mesh's (``<mesh>#<i>`` when it has several primitives).
    """

    positions: np.ndarray
    triangles: np.ndarray | None = None
    lines: np.ndarray | None = None
    points: np.ndarray | None = None
    normals: np.ndarray | None = None
    colors: np.ndarray | None = None
    texcoords: np.ndarray | None = None
    material: int | None = None
    tracks: list[Track] = dataclasses.field(default_factory=list)
    name: str = ""

    def primitive_count(self) -> int:
        for arr in (self.triangles, self.lines, self.points):
            if arr is not None:
                return len(arr)
        return 0


@dataclasses.dataclass(eq=False)
class SourceMesh:
    """A mesh; the same object used by several nodes becomes one Prototype."""

    name: str
    primitives: list[SourcePrimitive]
    extras: dict[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(eq=False)
class SourceMaterial:
    """A metallic-roughness material (glTF 2.0 terms), mapped to a spec-13 Material."""

    name: str = ""
    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    metallic: float = 1.0
    roughness: float = 1.0
    alpha_mode: str = "OPAQUE"  # OPAQUE, MASK, BLEND
    alpha_cutoff: float = 0.5
    unlit: bool = False
    texture: int | None = None  # index into SourceScene.textures (base color texture)
    extras: dict[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(eq=False)
class SourceTexture:
    """An image kept as its original file bytes, with how it is sampled.

    `wrap_s`/`wrap_t`: ``repeat``, ``clamp`` or ``mirror``; `filter`:
    ``nearest``, ``linear`` or ``mipmap`` (the HoloWeb Texture's choices).
    """

    name: str
    data: bytes
    mime_type: str = ""
    uri: str = ""
    wrap_s: str = "repeat"
    wrap_t: str = "repeat"
    filter: str = "mipmap"


@dataclasses.dataclass(eq=False)
class SourceLight:
    """A punctual light: ``directional``, ``point``, ``spot`` or ``ambient``.

    `intensity` in the source's photometric unit (glTF: candela or lux);
    `range` in source units, None = infinite; cone angles in radians;
    `enabled`: False for a light that is switched off (spec 8.4 on/off).
    """

    name: str = ""
    kind: str = "point"
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    range: float | None = None
    inner_cone: float = 0.0
    outer_cone: float = np.pi / 4
    enabled: bool = True


@dataclasses.dataclass(eq=False)
class SourceCamera:
    """A camera: ``perspective`` (yfov radians) or ``orthographic`` (xmag/ymag half-sizes)."""

    name: str = ""
    kind: str = "perspective"
    yfov: float = 0.8
    aspect: float | None = None
    znear: float = 0.01
    zfar: float | None = None
    xmag: float = 1.0
    ymag: float = 1.0


@dataclasses.dataclass(eq=False)
class BakedFrames:
    """Deforming animation (skin, morph) sampled at `times` (seconds): one mesh per frame.

    The frames are in the node's local frame.  Skinned meshes ignore their
    node's transform (glTF 2.0, skins), so importers bake them in scene
    coordinates and hang them on a new root node with an identity matrix.
    """

    times: np.ndarray
    frames: list[SourceMesh]


@dataclasses.dataclass(eq=False)
class SourceNode:
    """A node of the source hierarchy.

    `matrix` is the local rest transform.  `tracks` animate ``translation``,
    ``rotation`` and ``scale`` (they replace the rest value of that part while
    the clip plays).  `instances` (EXT_mesh_gpu_instancing, PointInstancer): when
    given, `mesh` is drawn once per instance matrix (relative to the node)
    instead of once at the node.  `lod_levels` are coarser alternatives for
    this node (same parent), finest first; `lod_coverage[i]` is the screen
    coverage (fraction of the image height) below which level i gives way to
    level i + 1, decreasing (MSFT_lod; missing values: halving); `lod_distances`, when given,
    are the LOD operator's own switch distances instead (spec 7.13; what hwtool's USD export
    keeps in customData).  `baked`:
    deforming animation frames drawn instead of `mesh`.  `switch` = (seconds per cycle,
    looping): the children are frames shown one at a time, in order, by a TLoop (spec 7.10;
    USD visibility switching between siblings).
    """

    name: str = ""
    matrix: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))
    children: list["SourceNode"] = dataclasses.field(default_factory=list)
    mesh: SourceMesh | None = None
    light: SourceLight | None = None
    camera: SourceCamera | None = None
    tracks: list[Track] = dataclasses.field(default_factory=list)
    instances: list[np.ndarray] = dataclasses.field(default_factory=list)
    lod_levels: list["SourceNode"] = dataclasses.field(default_factory=list)
    lod_coverage: list[float] = dataclasses.field(default_factory=list)
    baked: BakedFrames | None = None
    extras: dict[str, Any] = dataclasses.field(default_factory=dict)
    path: str = ""  # where the node is in the source, for messages (e.g. "/nodes/3")
    switch: tuple[float, bool] | None = None
    lod_distances: tuple[float, ...] = ()


@dataclasses.dataclass(eq=False)
class SourceScene:
    """The whole source scene.

    `meters_per_unit` and `up_axis` ("Y" or "Z") describe the source's
    units and axes; `clip_length` (seconds) is the length of the imported
    animation clip (None: the longest track).  `background` is an RGB sky
    color, `fog` an optional (color, near, far) tuple in source units.
    """

    name: str = ""
    roots: list[SourceNode] = dataclasses.field(default_factory=list)
    materials: list[SourceMaterial] = dataclasses.field(default_factory=list)
    textures: list[SourceTexture] = dataclasses.field(default_factory=list)
    meters_per_unit: float = 1.0
    up_axis: str = "Y"
    clip_name: str = ""
    clip_length: float | None = None
    background: tuple[float, float, float] | None = None
    fog: tuple[tuple[float, float, float], float, float] | None = None
    extras: dict[str, Any] = dataclasses.field(default_factory=dict)
