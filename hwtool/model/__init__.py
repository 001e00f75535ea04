"""The HoloWeb object model (spec chapters 3-10): the authoring API of hwtool.

Build a world the way a ``.hwt`` file reads::

    from hwtool.model import Scene, HRoot, Group, RPath, GenOri, Flags
    spin = RPath(points=[(0, 0, 0, 0, 1), (0.5, 0, 1, 0, 0), (1, 0, 0, 0, -1)], forward_time=4)
    arm = Group(name="arm", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM,
                transform=GenOri(translation=(0, 10, 0)), children=[spin])
    scene = Scene([HRoot(position="0, 0, 0", children=[arm])])

Every kind is a dataclass; its components (``fields_of(kind)``) are in the
order of its spec table.  See docs/object-model.md.
"""

from .appearance import Material, Texture
from .aspects import (ASPECT_KINDS, LIGHT_COUNT, BackgroundRamp, BackgroundTexture, Clip, Fade, Fog,
                      Light, Sky)
from .enums import (AvatarCenter, BackgroundMapping, DistancePolicy, LightType, LoadPolicy,
                    ProximityTrigger, SoundType, TextAlign, TextStyle, TextureFilter, TextureWrap,
                    UnloadPolicy, Waveform, World)
from .fields import Component, CType, component, fields_of
from .flags import Flags
from .geometry import BufferType, CompressedGeometry, DataPresent
from .groups import GROUP_KINDS, Group, HRoot, Instance, Prototype
from .java import Java
from .node import KINDS_BY_ID, KINDS_BY_NAME, Located, Node, children_of
from .operators import (ATTRIBUTE_OPERATORS, LOD, SPLINE_OPERATORS, SWITCH_OPERATORS,
                        TRANSFORM_OPERATORS, Colorer, ElementalOperator, Movie, Opacator, PPath,
                        PRPath, RPath, Scaler, Sound, TLoop)
from .scene import Scene
from .shapes import Collision, Geom, Text
from .spheres import EnvironmentProximitySphere, Link, ProximitySphere
from .transform import GenOri, GenOriError
from .ucoord import UniverseCoord, UniverseCoordError
from .viewing import AvatarSoul, TeleportTarget

ALL_KINDS = tuple(KINDS_BY_ID[k] for k in sorted(KINDS_BY_ID))

__all__ = [
    "ALL_KINDS", "ASPECT_KINDS", "ATTRIBUTE_OPERATORS", "GROUP_KINDS", "KINDS_BY_ID", "KINDS_BY_NAME",
    "LIGHT_COUNT", "SPLINE_OPERATORS", "SWITCH_OPERATORS", "TRANSFORM_OPERATORS",
    "AvatarCenter", "AvatarSoul", "BackgroundMapping", "BackgroundRamp", "BackgroundTexture",
    "BufferType", "Clip", "Collision", "Colorer", "Component", "CompressedGeometry", "CType",
    "DataPresent", "DistancePolicy", "ElementalOperator", "EnvironmentProximitySphere", "Fade",
    "Flags", "Fog", "GenOri", "GenOriError", "Geom", "Group", "HRoot", "Instance", "Java", "LOD",
    "Light", "LightType", "Link", "LoadPolicy", "Located", "Material", "Movie", "Node", "Opacator",
    "PPath", "PRPath", "ProximitySphere", "ProximityTrigger", "Prototype", "RPath", "Scaler",
    "Scene", "Sky", "Sound", "SoundType", "TLoop", "TeleportTarget", "Text", "TextAlign",
    "TextStyle", "Texture", "TextureFilter", "TextureWrap", "UniverseCoord", "UniverseCoordError",
    "UnloadPolicy", "Waveform", "World", "children_of", "component", "fields_of",
]
