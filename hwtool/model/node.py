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

from .coerce import coerce_node
from .fields import CType, component
from .flags import Flags
from .transform import IDENTITY, GenOri

KINDS_BY_NAME: dict[str, type["Node"]] = {}
KINDS_BY_ID: dict[int, type["Node"]] = {}


@dataclasses.dataclass(eq=False, repr=False)
class Node:
    """Components every object has: annotation flags and an optional Unicode name."""

    KIND: ClassVar[str] = ""
    KIND_ID: ClassVar[int] = 0

    flags: Flags = component(CType.FLAGS, Flags.NONE, enum=Flags, spec="Flags")
    name: str = component(CType.STR, "", spec="(Name)")

    def __post_init__(self):
        coerce_node(self)

    def __repr__(self) -> str:
        """Kind, name and the components that differ from their defaults; nodes by kind and name."""
        parts = []
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.default is not dataclasses.MISSING and value == f.default:
                continue
            if f.default_factory is not dataclasses.MISSING and value == f.default_factory():
                continue
            parts.append(f"{f.name}={_short(value)}")
        return f"{self.KIND or type(self).__name__}({', '.join(parts)})"

    def coerce(self) -> "Node":
        """Bring every component to its stored form again (after assigning attributes)."""
        coerce_node(self)
        return self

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


@dataclasses.dataclass(eq=False, repr=False)
class Located(Node):
    """A node with a Transform (gen_ori, spec 4.2, 6.1.1): every kind except HRoot (spec 3.1).

    Declaration order is Flags, (Name), Transform, ...: the base's Name comes
    before the Transform, the one place where it differs from the spec tables
    (which list Flags, Transform, (Name)).
    """

    transform: GenOri = component(CType.GEN_ORI, IDENTITY, spec="Transform")


def _short(value) -> str:
    if isinstance(value, Node):
        return f"<{value.KIND} {value.name!r}>" if value.name else f"<{value.KIND}>"
    if isinstance(value, list) and value and isinstance(value[0], Node):
        return f"[{len(value)} nodes]"
    return repr(value)


def children_of(node: Node) -> list[Node]:
    """Child nodes of a group kind (a CHILDREN component), [] for leaf kinds.

    Anything but a list or tuple (a script's mistake, reported by validation)
    counts as no children, so walks never trip over it.
    """
    kids = getattr(node, "children", None)
    return kids if isinstance(kids, (list, tuple)) else []
