"""One preview run: pick the viewer, evaluate the world, render (what `hwtool preview` and `diff` call).

Viewer choice (spec 5.1.3, 8.1, 8.2): ``camera=NAME`` uses the TeleportTarget or
AvatarSoul of that name at the frame's time (so an animated platform moves);
otherwise the automatic camera frames the bounds of what is drawn (``fit``),
from `azimuth` degrees around +Y and 20 degrees above.  The world is measured
without a viewer first (finest LODs, immediate links), then evaluated again from
the chosen eye, so LOD choice, active aspects and proximity links follow the
real viewer.

Clip distances: an active Clip aspect decides (spec 8.7); otherwise far is just
beyond the farthest vertex and near just short of the nearest point any mesh's
bounding box allows inside the view, but no closer than far / 10**4 (the float32
depth buffer's useful range).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import UsageError
from ..model import Scene
from ..options import ConvertOptions
from .camera import DEFAULT_FOV, Camera, fit_bounds
from .evaluate import Evaluator
from .frame import Frame
from .render import RenderResult, render

NEAR_FAR_RATIO = 1e-4
ELEVATION = 20.0
AZIMUTH = 30.0


@dataclasses.dataclass
class Shot:
    """One rendered picture and how it was made."""

    time: float
    camera: Camera
    result: RenderResult
    frame: Frame


def _depth_range(frame: Frame, camera: Camera, aspect: float) -> tuple[float, float] | None:
    """A safe near distance and the farthest vertex depth along the view direction, or None.

    Far: depth is linear over a triangle, so its maximum is at a vertex.  Near: no
    point of a mesh is closer to the eye than the mesh's bounding box, and a point
    inside the view frustum at distance r has depth >= r * cos(angle to the
    frustum's corner); the nearest *vertex* would not do (a large triangle can pass
    much closer than its corners).
    """
    eye = np.asarray(camera.eye, dtype=np.float64)
    forward = camera.forward()
    t = np.tan(np.radians(camera.fov_y) / 2.0)
    cos_corner = 1.0 / np.sqrt(1.0 + t * t * (1.0 + aspect * aspect))
    near, far = np.inf, -np.inf
    for mesh in frame.meshes:
        if len(mesh.positions) == 0:
            continue
        p = np.asarray(mesh.positions, dtype=np.float64)
        d = (p[:, 0] - eye[0]) * forward[0] + (p[:, 1] - eye[1]) * forward[1] + (p[:, 2] - eye[2]) * forward[2]
        if d.max() <= 0:
            continue
        far = max(far, float(d.max()))
        lo, hi = p.min(axis=0), p.max(axis=0)
        box_distance = float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - eye, eye - hi))))
        near = min(near, box_distance * cos_corner)
    return (near, far) if np.isfinite(far) else None


def with_clip_distances(camera: Camera, frame: Frame, aspect: float = 4 / 3) -> Camera:
    """`camera` with near/far from the active Clip aspect, else from the frame's extent
    (`_depth_range`), near no closer than far * NEAR_FAR_RATIO."""
    clip = frame.environment.clip
    if clip is not None:
        near, far = clip
        if 0 < near < far:
            return dataclasses.replace(camera, near=float(near), far=float(far))
    span = _depth_range(frame, camera, aspect)
    if span is None:
        return camera
    lo, hi = span
    far = hi * 1.01 + 1e-9
    near = max(lo * 0.99, far * NEAR_FAR_RATIO)
    if near >= far:  # everything lies off to the side: nothing is visible anyway
        near = far * NEAR_FAR_RATIO
    return dataclasses.replace(camera, near=near, far=far)


class Previewer:
    def __init__(self, scene: Scene, *, source: str | Path | None = None,
                 options: ConvertOptions | None = None, diag: Diagnostics | None = None):
        self.diag = diag if diag is not None else Diagnostics()
        self.evaluator = Evaluator(scene, source=source, options=options, diag=self.diag)

    def viewpoint_names(self, t: float = 0.0) -> list[str]:
        return [vp.name for vp in self.evaluator.viewpoints(t) if vp.name]

    def camera(self, t: float, width: int, height: int, *, name: str | None = None,
               fov: float = DEFAULT_FOV, azimuth: float = AZIMUTH, over: list[float] | None = None) -> Camera:
        """The viewer at time t: the named viewpoint, or the automatic framing camera.

        `over`: frame the union of the bounds at these times instead (one steady
        camera for a whole animation).
        """
        if name is not None:
            for vp in self.evaluator.viewpoints(t):
                if vp.name == name:
                    return vp.camera(fov)
            names = ", ".join(sorted(set(self.viewpoint_names(t)))) or "none"
            raise UsageError(f"no TeleportTarget or AvatarSoul named '{name}' (have: {names})",
                             code="HW-E-PREVIEW-CAMERA")
        boxes = [b for b in (self.evaluator.frame(u, None).bounds() for u in (over or [t])) if b is not None]
        bounds = (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)) if boxes else None
        if bounds is None:
            return Camera(eye=(0.0, 0.0, 0.0), fov_y=fov, near=1.0, far=1000.0, name="(empty)")
        cam = fit_bounds(*bounds, fov_y=fov, aspect=width / height, azimuth_deg=azimuth,
                         elevation_deg=ELEVATION)
        return dataclasses.replace(cam, name="(fit)")

    def shot(self, t: float, width: int, height: int, *, samples: int = 1, name: str | None = None,
             fov: float = DEFAULT_FOV, azimuth: float = AZIMUTH, camera: Camera | None = None) -> Shot:
        """Render time t from `camera`, else from `camera(t, ...)` (near/far fitted to the frame)."""
        if camera is None:
            camera = self.camera(t, width, height, name=name, fov=fov, azimuth=azimuth)
        frame = self.evaluator.frame(t, camera)
        camera = with_clip_distances(camera, frame, width / height)
        return Shot(t, camera, render(frame, camera, width, height, samples), frame)
