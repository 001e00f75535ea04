"""What one picture is made of: the world evaluated at a time t, ready to rasterize.

`evaluate.py` produces a `Frame` from a Scene (animation, LOD, environment,
links applied); `render.py` turns a Frame and a `Camera` into pixels.  All
positions are float64 in the frame of the viewer's HRoot (every other root
placed relative to it exactly), so the numbers stay small near the viewer.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass
class Surface:
    """Fixed-function material terms (spec 9.1 Material, OpenGL glMaterial).

    Ambient and diffuse reflectance come from the geometry's colour (vertex
    colours, else the Geom's colour), as with GL_COLOR_MATERIAL; the Material
    supplies the rest.
    """

    specular: tuple[float, float, float] = (0.0, 0.0, 0.0)
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shininess: float = 0.0
    ambient: tuple[float, float, float] = (1.0, 1.0, 1.0)  # ambient reflectance = ambient x colour
    diffuse: tuple[float, float, float] = (1.0, 1.0, 1.0)  # diffuse reflectance = diffuse x colour


@dataclasses.dataclass(eq=False)
class TextureImage:
    """A decoded texture: (h, w, 4) float32 rgba in [0, 1], rows top to bottom, and its modes."""

    pixels: np.ndarray
    wrap_s: int = 0  # model.enums.TextureWrap
    wrap_t: int = 0
    filter: int = 1  # model.enums.TextureFilter

    @property
    def has_alpha(self) -> bool:
        return bool((self.pixels[..., 3] < 1.0).any())


@dataclasses.dataclass
class Mesh:
    positions: np.ndarray  # (N, 3) float64
    triangles: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3), np.int32))
    lines: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2), np.int32))
    points: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int32))
    normals: np.ndarray | None = None  # (N, 3), any length
    colors: np.ndarray | None = None  # (N, 3) or (N, 4) in [0, 1]
    texcoords: np.ndarray | None = None  # (N, 2)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    opacity: float = 1.0
    surface: Surface = dataclasses.field(default_factory=Surface)
    texture: int = -1  # index into Frame.textures
    lit: bool = True  # triangles are lit; text and movie frames are not
    name: str = ""


@dataclasses.dataclass
class LightSource:
    """One of the eight numbered lights (spec 8.4), in the viewer root's frame."""

    kind: str  # "ambient", "directional", "local", "spot"
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)  # where the light shines
    spot_cutoff: float = math.pi  # half-angle, radians; pi = no cone
    spot_exponent: float = 0.0
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)  # constant, linear, quadratic
    number: int = 0
    eye_fixed: bool = False  # the browser's headlight: position/direction in eye space


@dataclasses.dataclass
class DepthCue:
    """Fog as two reference planes (spec 8.6): scale 1 = clear, 0 = background colour."""

    front_distance: float
    front_scale: float
    rear_distance: float
    rear_scale: float

    def factor(self, depth: np.ndarray) -> np.ndarray:
        span = self.rear_distance - self.front_distance
        if span <= 0:
            t = (depth >= self.rear_distance).astype(np.float64)
        else:
            t = np.clip((depth - self.front_distance) / span, 0.0, 1.0)
        return self.front_scale + (self.rear_scale - self.front_scale) * t


DEFAULT_BACKGROUND = (0.18, 0.2, 0.24)


@dataclasses.dataclass
class Environment:
    """The active aspects (spec 8.3-8.8), defaults where no sphere defines one."""

    lights: list[LightSource] = dataclasses.field(default_factory=list)
    ambient: tuple[float, float, float] = (0.2, 0.2, 0.2)  # global ambient (GL's default)
    background: tuple[float, float, float] = DEFAULT_BACKGROUND  # Sky colour, also the fog colour
    background_ramp: tuple | None = None  # ((t, r, g, b), ...), t 0 = straight down, 1 = up
    background_texture: tuple | None = None  # (TextureImage, BackgroundMapping value)
    fog: DepthCue | None = None
    clip: tuple[float, float] | None = None  # front, rear distances from the eye
    fade: tuple[tuple[float, float, float], float] | None = None  # colour, level
    sources: dict[str, str] = dataclasses.field(default_factory=dict)  # attribute -> node path


@dataclasses.dataclass
class Frame:
    meshes: list[Mesh] = dataclasses.field(default_factory=list)
    textures: list[TextureImage] = dataclasses.field(default_factory=list)
    environment: Environment = dataclasses.field(default_factory=Environment)

    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Axis-aligned box of everything drawn, or None for an empty frame."""
        boxes = [(m.positions.min(axis=0), m.positions.max(axis=0)) for m in self.meshes if len(m.positions)]
        if not boxes:
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)
