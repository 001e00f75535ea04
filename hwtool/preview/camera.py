"""The viewer: eye position, orientation, field of view, clip distances (spec 5.1, 8.1, 8.2).

HoloWeb gives an application no camera matrix, only a viewing platform: a gen_ori
plus an avatar centre mode (spec 5.1.3).  A flat-screen preview turns that into
a camera with these nominal calibration values (documented in docs/preview.md):

- `NOMINAL_EYE_HEIGHT` (160 cm): for ``avatar_feet`` the transform places the
  point on the floor below the eyes, so the eye is that far up the platform's +Y.
- ``avatar_head``: the transform places the point between the eyes: the eye.
- `NOMINAL_SCREEN_DISTANCE` (60 cm): for ``avatar_gods_eye`` the transform places
  the centre of the display window; the eye sits that far in front of it (+Z,
  toward the viewer), looking through it.

Both offsets are physical lengths, so they scale with the platform's scale (the
viewer's size in the virtual world, spec 5.1.2).  The camera looks down its
local -Z with +Y up (spec 4.1 conventions, as GL).

Positions are in the frame of one HRoot (`root`, an index into the scene's
roots); the renderer places every other root relative to it exactly
(`evaluate.py`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..model import quat

DEFAULT_FOV = 45.0
NOMINAL_EYE_HEIGHT = 160.0
NOMINAL_SCREEN_DISTANCE = 60.0


@dataclasses.dataclass(frozen=True)
class Camera:
    eye: tuple[float, float, float]
    rotation: tuple[float, float, float, float] = quat.IDENTITY
    fov_y: float = DEFAULT_FOV  # degrees, vertical
    near: float = 1.0
    far: float = 1.0e4
    root: int = 0
    scale: float = 1.0  # viewer scale: physical centimetres -> virtual ones
    name: str = ""

    def basis(self) -> np.ndarray:
        """3x3 camera-to-world rotation: columns are the camera's right, up and back axes."""
        return np.asarray(quat.to_matrix3(self.rotation), dtype=np.float64)

    def forward(self) -> np.ndarray:
        return -self.basis()[:, 2]

    def focal(self, width: int, height: int) -> tuple[float, float]:
        """Projection scale factors (x_clip = fx * x_eye, y_clip = fy * y_eye)."""
        fy = 1.0 / math.tan(math.radians(self.fov_y) / 2.0)
        return fy * height / width, fy

    def gl_projection(self, width: int, height: int) -> np.ndarray:
        """The equivalent OpenGL projection matrix (used to compare with llvmpipe)."""
        fx, fy = self.focal(width, height)
        n, f = self.near, self.far
        return np.array([[fx, 0, 0, 0], [0, fy, 0, 0],
                         [0, 0, (f + n) / (n - f), 2 * f * n / (n - f)], [0, 0, -1, 0]])

    def to_json(self) -> dict:
        return {"name": self.name, "root": self.root, "position": [float(v) for v in self.eye],
                "orientation": [float(v) for v in self.rotation], "fov_y_deg": float(self.fov_y),
                "near": float(self.near), "far": float(self.far), "viewer_scale": float(self.scale)}


def eye_of_platform(translation, rotation, scale: float, center: int) -> tuple[float, float, float]:
    """The eye point of a viewing platform gen_ori in `center` mode (spec 5.1.3, 8.1)."""
    from ..model.enums import AvatarCenter

    offset = {AvatarCenter.FEET: (0.0, NOMINAL_EYE_HEIGHT, 0.0),
              AvatarCenter.HEAD: (0.0, 0.0, 0.0),
              AvatarCenter.GODS_EYE: (0.0, 0.0, NOMINAL_SCREEN_DISTANCE)}[AvatarCenter(center)]
    dx, dy, dz = quat.rotate(rotation, offset)
    tx, ty, tz = translation
    return (tx + scale * dx, ty + scale * dy, tz + scale * dz)


def look_rotation(forward, up=(0.0, 1.0, 0.0)) -> tuple[float, float, float, float]:
    """Quaternion turning the camera's -Z to `forward` with +Y as close to `up` as possible."""
    f = np.asarray(forward, dtype=np.float64)
    f = f / np.linalg.norm(f)
    u = np.asarray(up, dtype=np.float64)
    if abs(float(np.dot(f, u))) > 0.999:
        u = np.array([0.0, 0.0, -1.0]) if f[1] > 0 else np.array([0.0, 0.0, 1.0])
    right = np.cross(f, u)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, f)
    m = np.stack([right, true_up, -f], axis=1)
    return quat.from_matrix3(m)


def fit_bounds(lo, hi, *, fov_y: float = DEFAULT_FOV, aspect: float = 4 / 3,
               azimuth_deg: float = 30.0, elevation_deg: float = 20.0, root: int = 0) -> Camera:
    """A camera framing the box [lo, hi] (its bounding sphere fills the view).

    The view direction comes from `azimuth_deg` around +Y (0 = looking down -Z
    from the +Z side) and `elevation_deg` above the horizon; near and far
    enclose the sphere with a margin.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    center = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    half_v = math.radians(fov_y) / 2.0
    half_h = math.atan(math.tan(half_v) * aspect)
    distance = radius / math.sin(min(half_v, half_h)) * 1.02
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    back = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    eye = center + back * distance
    near = max(distance - radius * 1.05, distance * 1e-3)
    far = distance + radius * 1.05
    return Camera(tuple(float(v) for v in eye), look_rotation(-back), fov_y, near, far, root)
