"""Handles on the viewer: AvatarSoul and TeleportTarget (spec 5.1.3, 8.1, 8.2)."""

from __future__ import annotations

import dataclasses

from .enums import AvatarCenter
from .fields import CType, component
from .node import Located


@dataclasses.dataclass(eq=False, repr=False)
class AvatarSoul(Located):
    """A movable view platform (Table 8-1); its Transform is the virtual half of the view transform.

    The viewer looks along the local -Z axis with +Y up (spec 4.1 conventions).
    """

    KIND = "AvatarSoul"
    KIND_ID = 32

    center: AvatarCenter = component(CType.ENUM, AvatarCenter.HEAD, enum=AvatarCenter,
                                     spec="avatar soul center")


@dataclasses.dataclass(eq=False, repr=False)
class TeleportTarget(Located):
    """A place to go (Table 8-2): teleporting copies its Transform and center into an AvatarSoul."""

    KIND = "TeleportTarget"
    KIND_ID = 33

    center: AvatarCenter = component(CType.ENUM, AvatarCenter.HEAD, enum=AvatarCenter,
                                     spec="TeleportTarget center")
