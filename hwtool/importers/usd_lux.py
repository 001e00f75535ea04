"""UsdLux lights and UsdGeom cameras as the format-neutral SourceLight / SourceCamera (spec 8.1-8.4).

- DistantLight -> directional, SphereLight -> point (a ShapingAPI cone under
  90 degrees: spot, softness -> inner cone, else ``shaping:focus`` -- UsdLux's
  off-axis cosine power -- as the spot exponent), DiskLight/RectLight -> a 90
  degree spot and CylinderLight/other lights -> point (area lights
  approximated, with a warning), DomeLight -> ambient.  The emission
  ``color x intensity x 2^exposure`` is handed over as a unit-peak colour and
  that peak as the intensity.
- Cameras -> perspective (vertical aperture and focal length give the field
  of view) or orthographic (apertures are tenths of a unit); clippingRange ->
  near/far.
- Time samples of a light's or camera's own values (colour, intensity, focal
  length, ...) have no HoloWeb counterpart: the values at the start, with
  HW-W-USD-ANIMATION-DROPPED.
"""

from __future__ import annotations

import math

import numpy as np
from pxr import UsdGeom, UsdLux

from ..diagnostics import Diagnostics
from .scenebuild_source import SourceCamera, SourceLight
from .usd_stage import attr_floats, attr_value


def light(prim, time, diag: Diagnostics) -> SourceLight:
    """A UsdLux light as a SourceLight (spec 8.4 light types)."""
    api = UsdLux.LightAPI(prim)

    def get(attr, default, width=1):
        return attr_floats(attr, time, default, width)

    _warn_animated(prim, [api.GetColorAttr(), api.GetIntensityAttr(), api.GetExposureAttr()], "light", diag)
    color = np.array(get(api.GetColorAttr(), (1.0, 1.0, 1.0), 3), dtype=np.float64)
    intensity = get(api.GetIntensityAttr(), 1.0) * 2.0 ** get(api.GetExposureAttr(), 0.0)
    # USD's emission is color x intensity (Blender writes dim colours with big intensities);
    # hand scenebuild that product as a unit-peak colour and the peak as the intensity
    emitted = np.clip(color * intensity, 0.0, None)
    peak = float(emitted.max()) if np.all(np.isfinite(emitted)) else 0.0
    if peak > 0:
        color, intensity = emitted / peak, peak
    kind = prim.GetTypeName()
    out = SourceLight(name=prim.GetName(), color=tuple(float(c) for c in color), intensity=intensity)
    shaping = UsdLux.ShapingAPI(prim) if prim.HasAPI(UsdLux.ShapingAPI) else None
    cone = get(shaping.GetShapingConeAngleAttr(), 90.0) if shaping else 180.0
    if kind == "DistantLight":
        out.kind = "directional"
    elif kind == "DomeLight":
        out.kind = "ambient"
    elif cone < 90.0:
        out.kind = "spot"
        out.outer_cone = math.radians(cone)
        softness = get(shaping.GetShapingConeSoftnessAttr(), 0.0)
        focus = shaping.GetShapingFocusAttr()
        if softness == 0.0 and focus.HasAuthoredValue():
            # focus is "an off-axis cosine power exponent" (UsdLux), the spot exponent of spec
            # 8.4: the inner cone that gives it back (scenebuild: 128 (1 - inner / outer)^2)
            softness = math.sqrt(min(max(get(focus, 0.0), 0.0), 128.0) / 128.0)
        out.inner_cone = math.radians(cone) * (1.0 - min(max(softness, 0.0), 1.0))
    elif kind in ("DiskLight", "RectLight"):
        out.kind = "spot"
        out.outer_cone = math.pi / 2
        out.inner_cone = 0.0
        diag.warn("HW-W-USD-AREA-LIGHT", f"{kind} approximated by a 90 degree spot light",
                  str(prim.GetPath()))
    else:
        out.kind = "point"
        if kind not in ("SphereLight",):
            diag.warn("HW-W-USD-AREA-LIGHT", f"{kind} approximated by a point light",
                      str(prim.GetPath()))
    return out


def camera(prim, time, diag: Diagnostics) -> SourceCamera:
    """A UsdGeom camera as a SourceCamera (a TeleportTarget, spec 8.1-8.2)."""
    cam = UsdGeom.Camera(prim)
    _warn_animated(prim, [cam.GetFocalLengthAttr(), cam.GetHorizontalApertureAttr(),
                          cam.GetVerticalApertureAttr(), cam.GetClippingRangeAttr()], "camera", diag)

    focal = attr_floats(cam.GetFocalLengthAttr(), time, 50.0)
    h_ap = attr_floats(cam.GetHorizontalApertureAttr(), time, 20.955)
    v_ap = attr_floats(cam.GetVerticalApertureAttr(), time, 15.2908)
    near, far = attr_floats(cam.GetClippingRangeAttr(), time, (1.0, 1000000.0), 2)
    out = SourceCamera(name=prim.GetName(), znear=near, zfar=far,
                       aspect=h_ap / v_ap if v_ap > 0 else None)
    if attr_value(cam.GetProjectionAttr(), time) == UsdGeom.Tokens.orthographic:
        out.kind = "orthographic"
        out.xmag, out.ymag = h_ap / 20.0, v_ap / 20.0  # apertures are tenths of a unit
    else:
        out.yfov = 2.0 * math.atan(v_ap / (2.0 * focal)) if focal > 0 else 0.8
    return out


def _warn_animated(prim, attrs, what: str, diag: Diagnostics) -> None:
    """HoloWeb animates a light or camera only by moving it (spec 7, 8): time samples of its own
    values are dropped, and said so (the values at the start are kept)."""
    moving = [a.GetBaseName() for a in attrs if a and a.GetNumTimeSamples() > 1]
    if moving:
        diag.warn("HW-W-USD-ANIMATION-DROPPED", f"{what} animation of {', '.join(moving)} not imported "
                  "(HoloWeb animates lights and cameras only by their transforms): values at the start",
                  str(prim.GetPath()))
