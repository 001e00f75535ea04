"""Which aspects are active, and what they make of the environment (spec 8.3-8.8).

The traversal (`evaluate.py`) records every aspect whose innermost enclosing
EnvironmentProximitySphere contains the viewer, with its *nesting* (how many
containing spheres enclose it).  Per attribute -- each light number, sky,
background ramp, background texture, fog, clip, fade -- the aspect with the
deepest nesting wins (spec 8.8: "the nearest enclosing environment proximity
sphere containing the viewer"); ties go to the smaller sphere, then to the
first in file order.  Aspects outside every sphere are never active (8.8: "it
must put them in a finite environment proximity sphere"); attributes no
sphere defines keep the browser defaults:

- light 0: a white directional *headlight* fixed to the eye, shining from the
  upper left (`HEADLIGHT`); lights 1-7 off; global ambient 0.2 (GL's default);
- background (and fog colour) `frame.DEFAULT_BACKGROUND`; no fog; no fade;
- clip distances from the scene's extent (`render` / `camera`).

Fog and clip distances in the physical world are multiplied by the viewer's
scale (spec 5.1.2); ``from_screen`` distances are measured from the god's-eye
screen, `NOMINAL_SCREEN_DISTANCE` (scaled) in front of the eye.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model import Clip, Fade, Fog, Light, Sky, BackgroundRamp, BackgroundTexture
from ..model.enums import DistancePolicy, LightType, World
from .camera import NOMINAL_SCREEN_DISTANCE
from .frame import DepthCue, Environment, LightSource

HEADLIGHT = LightSource("directional", color=(1.0, 1.0, 1.0), direction=(0.4, -0.5, -1.0),
                        number=0, eye_fixed=True)
_LIGHT_KIND = {LightType.AMBIENT: "ambient", LightType.DIRECTIONAL: "directional",
               LightType.LOCAL: "local", LightType.SPOT: "spot"}


@dataclasses.dataclass
class AspectRecord:
    node: object
    matrix: np.ndarray  # 4x4, the aspect's frame in the viewer root's frame
    parent_scale: float
    nesting: int
    sphere_radius: float
    order: int
    path: str
    texture: object = None  # resolved TextureImage of a BackgroundTexture


def attribute_of(node) -> str | None:
    """The environment attribute an aspect node defines (None for non-aspects)."""
    if isinstance(node, Light):
        return f"light{int(node.number)}"
    for kind, key in ((Sky, "sky"), (Fog, "fog"), (Clip, "clip"), (Fade, "fade"),
                      (BackgroundRamp, "background_ramp"), (BackgroundTexture, "background_texture")):
        if isinstance(node, kind):
            return key
    return None


def select(records: list[AspectRecord]) -> dict[str, AspectRecord]:
    """The winning aspect per attribute."""
    best: dict[str, AspectRecord] = {}
    for rec in records:
        key = attribute_of(rec.node)
        if key is None:
            continue
        current = best.get(key)
        rank = (-rec.nesting, rec.sphere_radius, rec.order)
        if current is None or rank < (-current.nesting, current.sphere_radius, current.order):
            best[key] = rec
    return best


def _light(rec: AspectRecord, color_override) -> LightSource:
    node = rec.node
    m = rec.matrix
    direction = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
    s = rec.parent_scale if rec.parent_scale > 0 else 1.0
    return LightSource(_LIGHT_KIND[LightType(node.light_type)],
                       color=tuple(color_override if color_override is not None else node.color),
                       position=tuple(m[:3, 3]), direction=tuple(direction / max(np.linalg.norm(direction), 1e-300)),
                       spot_cutoff=float(node.angle), spot_exponent=float(node.exponent),
                       attenuation=(1.0, float(node.attenuation1) / s, float(node.attenuation2) / (s * s)),
                       number=int(node.number))


def _eye_distance(policy, world, distance: float, viewer_scale: float) -> float:
    d = float(distance) * (viewer_scale if World(world) is World.PHYSICAL else 1.0)
    if DistancePolicy(policy) is DistancePolicy.FROM_SCREEN:
        d += NOMINAL_SCREEN_DISTANCE * viewer_scale
    return d


def build(records: list[AspectRecord], viewer_scale: float = 1.0, colors: dict | None = None) -> Environment:
    """The Environment the active aspects make; `colors` maps id(aspect) -> Colorer override."""
    colors = colors or {}
    chosen = select(records)
    env = Environment()
    lights = []
    for number in range(8):
        rec = chosen.get(f"light{number}")
        if rec is None:
            if number == 0:
                lights.append(HEADLIGHT)
            continue
        env.sources[f"light{number}"] = rec.path
        if rec.node.enabled:
            lights.append(_light(rec, colors.get(id(rec.node))))
    env.lights = lights
    if "sky" in chosen:
        rec = chosen["sky"]
        env.background = tuple(float(c) for c in colors.get(id(rec.node), rec.node.color))
        env.sources["sky"] = rec.path
    if "fog" in chosen:
        f = chosen["fog"].node
        env.fog = DepthCue(_eye_distance(f.front_policy, f.front_world, f.front_distance, viewer_scale),
                           float(f.front_scale),
                           _eye_distance(f.rear_policy, f.rear_world, f.rear_distance, viewer_scale),
                           float(f.rear_scale))
        env.sources["fog"] = chosen["fog"].path
    if "clip" in chosen:
        c = chosen["clip"].node
        env.clip = (_eye_distance(c.front_policy, c.front_world, c.front_distance, viewer_scale),
                    _eye_distance(c.rear_policy, c.rear_world, c.rear_distance, viewer_scale))
        env.sources["clip"] = chosen["clip"].path
    if "background_ramp" in chosen:
        env.background_ramp = tuple(tuple(float(v) for v in p) for p in chosen["background_ramp"].node.ramp)
        env.sources["background_ramp"] = chosen["background_ramp"].path
    if "background_texture" in chosen and chosen["background_texture"].texture is not None:
        rec = chosen["background_texture"]
        env.background_texture = (rec.texture, int(rec.node.mapping))
        env.sources["background_texture"] = rec.path
    if "fade" in chosen:
        fade = chosen["fade"].node
        env.fade = (tuple(float(c) for c in fade.color), float(fade.level))
        env.sources["fade"] = chosen["fade"].path
    return env
