"""Spatial triggers: EnvironmentProximitySphere, ProximitySphere and Link (spec 8.8-8.10, 3.1).

Radii are in the node's own units, so they grow with the accumulated scale of
the node's transform and its ancestors'; the centre is the node's location.
"""

from __future__ import annotations

import dataclasses

from .enums import LoadPolicy, ProximityTrigger, UnloadPolicy
from .fields import CType, component
from .node import Located


@dataclasses.dataclass(eq=False, repr=False)
class EnvironmentProximitySphere(Located):
    """Scopes the environment aspects of its group (spec 8.8).

    As the first child of a group: while the viewer is inside the sphere, the
    aspects in the rest of the group are active and override those of
    enclosing spheres.  Anywhere else it has no effect (validation warns).
    """

    KIND = "EnvironmentProximitySphere"
    KIND_ID = 64

    radius: float = component(CType.F64, 1000.0, spec="(radius)")


@dataclasses.dataclass(eq=False, repr=False)
class ProximitySphere(Located):
    """A trigger for Java code: the active avatar (or its hand) crossing the sphere (spec 8.10).

    Java nodes refer to proximity spheres in their arguments and sleep on
    "crossed into", "crossed out of", or test "still inside".
    """

    KIND = "ProximitySphere"
    KIND_ID = 65

    radius: float = component(CType.F64, 100.0, spec="(radius)")
    trigger: ProximityTrigger = component(CType.ENUM, ProximityTrigger.BODY, enum=ProximityTrigger,
                                          spec="(avatar body or hand)")


@dataclasses.dataclass(eq=False, repr=False)
class Link(Located):
    """An indirection to another HoloWeb file, loaded just in time (spec 3.1, 8.9).

    hwtool's decisions: `uri` is a relative reference (resolved against the
    linking file's folder; hwtool never fetches the network and refuses
    paths outside the input's folder unless --allow-external).  The linked
    file's HRoots are placed at the Link's location: their universe
    coordinates become translations relative to it (spec 6.4.1).
    `load_policy`: IMMEDIATE (with the linking file), PROXIMITY (when the
    active avatar comes within `radius`), MESSAGE (when Java asks).
    `unload_policy`: PROXIMITY (when the avatar is again beyond `radius`),
    RESOURCE (when the browser needs the memory back) or NEVER.
    """

    KIND = "Link"
    KIND_ID = 66

    uri: str = component(CType.STR, "", spec="(URI)")
    load_policy: LoadPolicy = component(CType.ENUM, LoadPolicy.PROXIMITY, enum=LoadPolicy, spec="(load policy)")
    unload_policy: UnloadPolicy = component(CType.ENUM, UnloadPolicy.RESOURCE, enum=UnloadPolicy,
                                            spec="(unload policy)")
    radius: float = component(CType.F64, 10000.0, spec="(radius)")
