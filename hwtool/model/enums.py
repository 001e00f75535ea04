"""The enumerated component types of HoloWeb objects (spec 7.1.2, 7.12, 8.1-8.7, 8.9, 9.1).

Every enum is an `IntEnum` whose values are the u8 stored in ``.hwb``; the
``.hwt`` spelling is the member name in lower case.  Values never change.
Enums the spec names are numbered in the order the spec lists them (from 0),
except `Waveform`, which uses the spec's own bit encoding (10.3.3).
"""

from __future__ import annotations

from enum import IntEnum


class Waveform(IntEnum):
    """Alpha sequencing waveform (spec 7.1.2).

    Numbered by the loop constants of HSJSetAniLoop (spec 10.3.3): FORWARD = 1,
    BACKWARD = 2, LOOP = 4, or-ed into the six legal combinations.
    """

    ONE_SHOT_FORWARD = 1
    ONE_SHOT_BACKWARD = 2
    ONE_SHOT_FORWARD_BACKWARD = 3
    LOOP_FORWARD = 5
    LOOP_BACKWARD = 6
    LOOP_FORWARD_BACKWARD = 7

    @property
    def forward(self) -> bool:
        return bool(self & 1)

    @property
    def backward(self) -> bool:
        return bool(self & 2)

    @property
    def looping(self) -> bool:
        return bool(self & 4)



class AvatarCenter(IntEnum):
    """Where an AvatarSoul / TeleportTarget transform is centred (spec 5.1.3, 8.1)."""

    FEET = 0
    HEAD = 1
    GODS_EYE = 2


class LightType(IntEnum):
    """Spec 8.4."""

    AMBIENT = 0
    DIRECTIONAL = 1
    LOCAL = 2
    SPOT = 3


class SoundType(IntEnum):
    """Spec 7.12."""

    AMBIENT = 0
    CONE = 1
    POINT = 2


class DistancePolicy(IntEnum):
    """Fog/clip reference plane relative to the eye or to the god's-eye screen (spec 8.6, 8.7)."""

    FROM_EYE = 0
    FROM_SCREEN = 1


class World(IntEnum):
    """Whether a fog/clip distance is in virtual or physical world units (spec 5.1.2, 8.6, 8.7)."""

    VIRTUAL = 0
    PHYSICAL = 1


class LoadPolicy(IntEnum):
    """When a Link loads its file (spec 8.9)."""

    IMMEDIATE = 0
    PROXIMITY = 1
    MESSAGE = 2


class UnloadPolicy(IntEnum):
    """When a loaded Link may be dropped again (spec 8.9); NEVER is hwtool's addition."""

    PROXIMITY = 0
    RESOURCE = 1
    NEVER = 2


class ProximityTrigger(IntEnum):
    """What crossing a ProximitySphere counts (spec 8.10: the avatar, or its hand)."""

    BODY = 0
    HAND = 1


class TextStyle(IntEnum):
    PLAIN = 0
    BOLD = 1
    ITALIC = 2
    BOLD_ITALIC = 3


class TextAlign(IntEnum):
    LEFT = 0
    CENTER = 1
    RIGHT = 2


class TextureWrap(IntEnum):
    REPEAT = 0
    CLAMP = 1
    MIRROR = 2


class TextureFilter(IntEnum):
    NEAREST = 0
    LINEAR = 1
    MIPMAP = 2


class BackgroundMapping(IntEnum):
    """How a BackgroundTexture covers the background."""

    SPHERE = 0   # equirectangular image on the sphere at infinity (u = azimuth, v = elevation)
    SCREEN = 1   # stretched over the window, fixed to the screen
