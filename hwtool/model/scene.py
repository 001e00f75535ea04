"""A HoloWeb file in memory: the HRoot nodes it holds (spec 3.2, 6.4.1).

HRoots are the only nodes without a parent; everything else hangs below one.
Importers produce a `Scene`, serializers and exporters consume one.
"""

from __future__ import annotations

import dataclasses

from .node import Node


@dataclasses.dataclass(eq=False)
class Scene:
    roots: list[Node] = dataclasses.field(default_factory=list)
