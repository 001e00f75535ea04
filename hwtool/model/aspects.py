"""Aspects, handles on the environment (spec 8.3-8.7): Light, Sky, BackgroundRamp,
BackgroundTexture, Fog, Clip, Fade.

An aspect takes effect only while it is active: when the viewer is inside the
EnvironmentProximitySphere that is the first child of the aspect's group (or
an enclosing one); the innermost sphere defining an attribute wins (spec 8.8).
"""

from __future__ import annotations

import dataclasses

from .enums import BackgroundMapping, DistancePolicy, LightType, World
from .fields import CType, component
from .node import Located

LIGHT_COUNT = 8


@dataclasses.dataclass(eq=False, repr=False)
class Light(Located):
    """A handle on one of the eight numbered light sources (Table 8-3, spec 8.4).

    The table's five components come first, in its order; the properties the
    text of 8.4 gives every light (its number 0-7, color, on/off) follow.
    hwtool's decisions, OpenGL-like (spec 2.3): position is the Transform's
    translation; directional and spot lights shine along the Transform's
    local -Z axis; `angle` is the spot cone half-angle in radians (0 .. pi/2);
    local and spot lights fade as 1 / (1 + attenuation1 * d + attenuation2 * d**2)
    with d in the light's parent's units; `exponent` is the spot
    concentration (GL_SPOT_EXPONENT, 0 .. 128).
    """

    KIND = "Light"
    KIND_ID = 48

    light_type: LightType = component(CType.ENUM, LightType.DIRECTIONAL, enum=LightType, spec="Light Type")
    angle: float = component(CType.F64, 0.7853981633974483, spec="Angle")
    attenuation1: float = component(CType.F64, 0.0, spec="Attenuation 1")
    attenuation2: float = component(CType.F64, 0.0, spec="Attenuation 2")
    exponent: float = component(CType.F64, 0.0, spec="Exponent")
    number: int = component(CType.U8, 0, spec="(light number 0-7, 8.4)")
    color: tuple[float, float, float] = component(CType.COLOR3F, (1.0, 1.0, 1.0), spec="(color, 8.4)")
    enabled: bool = component(CType.BOOL, True, spec="(on/off, 8.4)")


@dataclasses.dataclass(eq=False, repr=False)
class Sky(Located):
    """A handle on the background color, which is also the fog color (Table 8-4, spec 8.5).

    Table 8-4 lists no components, yet 8.5 says the sky's one value of
    interest is its color, set by HSJSetRGB or driven by a Colorer; hwtool
    stores it as `color` (a Colorer that is the first child of the Sky's
    group overrides it while it runs, as for geometry).
    """

    KIND = "Sky"
    KIND_ID = 49

    color: tuple[float, float, float] = component(CType.COLOR3F, (0.0, 0.0, 0.0), spec="(color, 8.5)")


@dataclasses.dataclass(eq=False, repr=False)
class BackgroundRamp(Located):
    """A handle on a background color ramp (spec 8.3; the spec names it only).

    hwtool's decision: a vertical gradient on the sphere at infinity.  `ramp`
    holds (t, r, g, b) points where t runs from 0 (straight down, elevation
    -90 degrees) to 1 (straight up, +90 degrees) in the viewer's vworld
    frame; the color is interpolated linearly in t.  Like an alpha sequence,
    t starts at 0, ends at 1 and never decreases.  When active it replaces the
    Sky color for drawing the background (fog still uses the Sky color).
    """

    KIND = "BackgroundRamp"
    KIND_ID = 50

    ramp: tuple = component(CType.RECORDS, ((0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
                            layout="dfff", spec="(t, r, g, b ramp)")


@dataclasses.dataclass(eq=False, repr=False)
class BackgroundTexture(Located):
    """A handle on a background texture (spec 8.3, 9.1; the spec names it only).

    hwtool's decision: `texture_index` resolves to a Texture node exactly as a
    Geom's does; `mapping` says whether the image wraps the sphere at
    infinity (equirectangular) or is fixed to the screen.  It is drawn over
    the BackgroundRamp / Sky color.
    """

    KIND = "BackgroundTexture"
    KIND_ID = 51

    texture_index: int = component(CType.U8, 1, spec="(texture index)")
    mapping: BackgroundMapping = component(CType.ENUM, BackgroundMapping.SPHERE, enum=BackgroundMapping,
                                           spec="(mapping)")


@dataclasses.dataclass(eq=False, repr=False)
class Fog(Located):
    """Depth cuing control values (Table 8-5, spec 8.6), in the table's order.

    Scale 1.0 is no fog, 0.0 fully fogged to the background (Sky) color; the
    fog amount is interpolated linearly between the front and rear reference
    planes.  The table's "rear distance policy: virtual_world, physical_world"
    is read as a `DistancePolicy` like the front one (a typo in the table).
    """

    KIND = "Fog"
    KIND_ID = 52

    front_policy: DistancePolicy = component(CType.ENUM, DistancePolicy.FROM_EYE, enum=DistancePolicy,
                                             spec="fog front distance policy")
    front_world: World = component(CType.ENUM, World.VIRTUAL, enum=World, spec="fog front world")
    front_distance: float = component(CType.F64, 0.0, spec="fog front distance")
    front_scale: float = component(CType.F32, 1.0, spec="fog front scale")
    rear_policy: DistancePolicy = component(CType.ENUM, DistancePolicy.FROM_EYE, enum=DistancePolicy,
                                            spec="fog rear distance policy")
    rear_world: World = component(CType.ENUM, World.VIRTUAL, enum=World, spec="fog rear world")
    rear_scale: float = component(CType.F32, 0.0, spec="fog rear scale")
    rear_distance: float = component(CType.F64, 10000.0, spec="fog rear distance")


@dataclasses.dataclass(eq=False, repr=False)
class Clip(Located):
    """Front and rear clipping plane control values (Table 8-6, spec 8.7), in the table's order."""

    KIND = "Clip"
    KIND_ID = 53

    front_policy: DistancePolicy = component(CType.ENUM, DistancePolicy.FROM_EYE, enum=DistancePolicy,
                                             spec="clip front distance policy")
    front_world: World = component(CType.ENUM, World.PHYSICAL, enum=World, spec="clip front world")
    front_distance: float = component(CType.F64, 10.0, spec="clip front distance")
    rear_policy: DistancePolicy = component(CType.ENUM, DistancePolicy.FROM_EYE, enum=DistancePolicy,
                                            spec="clip rear distance policy")
    rear_world: World = component(CType.ENUM, World.VIRTUAL, enum=World, spec="clip rear world")
    rear_distance: float = component(CType.F64, 100000.0, spec="clip rear distance")


@dataclasses.dataclass(eq=False, repr=False)
class Fade(Located):
    """Orthogonal color fading for scene fade-cuts (spec 8.3; the spec names it only).

    hwtool's decision: every pixel is mixed toward `color` by `level`:
    final = (1 - level) * scene + level * color; level 0 is no fade, 1 a
    fully faded (solid `color`) view.  A fade-cut animates `level` from Java.
    """

    KIND = "Fade"
    KIND_ID = 54

    color: tuple[float, float, float] = component(CType.COLOR3F, (0.0, 0.0, 0.0), spec="(fade color)")
    level: float = component(CType.F32, 0.0, spec="(fade level 0-1)")


ASPECT_KINDS = (Light, Sky, BackgroundRamp, BackgroundTexture, Fog, Clip, Fade)
