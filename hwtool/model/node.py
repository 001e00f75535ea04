"""The base of every HoloWeb object and the registry of object kinds (spec 3.1, 6.1).

Every node class is a dataclass whose components are declared with
`fields.component` in the order of its spec table.  Subclasses register
themselves by their `KIND` (the `.hwt` keyword) and `KIND_ID` (the `.hwb`
record kind, stable forever) so readers can look a kind up by either.

Nodes compare by identity (``eq=False``): a scene is a graph whose references
(Instance -> Prototype, Java arguments) point at node objects.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from .fields import CType, component
from .flags import Flags

KINDS_BY_NAME: dict[str, type["Node"]] = {}
KINDS_BY_ID: dict[int, type["Node"]] = {}


@dataclasses.dataclass(eq=False)
class Node:
    """Components every object has: annotation flags and an optional Unicode name."""

    KIND: ClassVar[str] = ""
    KIND_ID: ClassVar[int] = 0

    flags: Flags = component(CType.FLAGS, Flags.NONE, enum=Flags, spec="Flags")
    name: str = component(CType.STR, "", spec="(Name)")

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("KIND")
        if not kind:
            return  # an abstract intermediate class
        for table, key in ((KINDS_BY_NAME, kind), (KINDS_BY_ID, cls.KIND_ID)):
            other = table.get(key)
            if other is not None and other.__qualname__ != cls.__qualname__:
                raise TypeError(f"node kind {key!r} of {cls.__name__} is taken by {other.__name__}")
            table[key] = cls



def children_of(node: Node) -> list[Node]:
    """Child nodes of a group kind (a CHILDREN component), [] for leaf kinds."""
    return getattr(node, "children", None) or []
