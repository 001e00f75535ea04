"""Group kinds: HRoot, Group, Prototype, Instance (spec 3.1, 6.4, 6.4.1, 6.4.2, 9.1)."""

from __future__ import annotations

import dataclasses

from .fields import CType, component
from .node import Located, Node
from .ucoord import UniverseCoord


@dataclasses.dataclass(eq=False, repr=False)
class HRoot(Node):
    """A high-resolution root (Table 6-1): the only kind without a parent, and it must have none.

    `position` is absolute within the file; when the file is linked in by a
    parent file it becomes a translation relative to the Link (spec 6.4.1).
    HRoot has no Transform: its frame is its universe coordinate, unrotated,
    at scale 1.  Its flags are the group annotations of 6.4.
    """

    KIND = "HRoot"
    KIND_ID = 1

    position: UniverseCoord = component(CType.UCOORD, factory=UniverseCoord, spec="UniverseCoordinate")
    children: list[Node] = component(CType.CHILDREN, factory=list, spec="Children")


@dataclasses.dataclass(eq=False, repr=False)
class Group(Located):
    """The general group (Table 6-2).  When its first child is an elemental animation
    operator (or an EnvironmentProximitySphere), that child modifies the group and the
    ELE_ANI_* flags must say so (spec 3.1, 6.4)."""

    KIND = "Group"
    KIND_ID = 2

    children: list[Node] = component(CType.CHILDREN, factory=list, spec="Children")


@dataclasses.dataclass(eq=False, repr=False)
class Prototype(Located):
    """Head of a parameterized structure that Instances copy (spec 3.1, 9.1).

    hwtool's decisions, where the spec defers to "syntax":

    - A Prototype is a group; its subtree is a *definition* and is not
      displayed where it stands (like a VRML PROTO), only through Instances.
    - `parameters` are references to nodes inside the prototype's subtree:
      those nodes are the parameters ("individual fields of nodes can be
      marked as parameters" -- hwtool parameterizes whole nodes, which covers
      any field of them).
    - Its location scopes it (spec 3.1: "outside of this sphere the
      prototype cannot be instanced"), but the spec gives the sphere no
      radius; hwtool keeps the location and does not enforce a reach.
    - Prototypes do not nest through arguments and do not instance
      themselves, directly or through other prototypes (validation).
    """

    KIND = "Prototype"
    KIND_ID = 3

    children: list[Node] = component(CType.CHILDREN, factory=list, spec="Children")
    parameters: list[Node] = component(CType.REFS, factory=list, spec="(parameter nodes, 9.1)")


@dataclasses.dataclass(eq=False, repr=False)
class Instance(Located):
    """An instance of a Prototype (spec 9.1; annotated INSTANCE, spec 6.4).

    hwtool's decisions: an Instance is a group node (6.4: "Instance object
    group node") with a reference to its `prototype`; its children are the
    *arguments*, one per prototype parameter, in order and of the same kind:
    the instance displays the prototype's subtree, placed by the instance's
    transform, with the i-th parameter node replaced by the i-th child.  All
    parameters must be given, and no argument may contain a Prototype (9.1).
    """

    KIND = "Instance"
    KIND_ID = 4

    prototype: Node | None = component(CType.REF, None, spec="(Prototype reference, 9.1)")
    children: list[Node] = component(CType.CHILDREN, factory=list, spec="(arguments, 9.1)")


GROUP_KINDS = (HRoot, Group, Prototype, Instance)
