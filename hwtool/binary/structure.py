"""The node tree as both file forms see it: pre-order numbering, checks, unknown records.

A `.hwb` file is the scene's nodes in pre-order (each HRoot, then its subtree);
a node's index in that order is how references (Instance -> Prototype, Java
arguments; spec 9.1, 10.1) are written, in `.hwb` as numbers and in `.hwt` as
labels.  `.hwt` uses the same numbering, so both forms share this module.

Every walk here is iterative, so a hostile or accidental cycle, a node shared
between two parents, or a 100,000-deep chain fails with an `HwError` and never
a `RecursionError` (CONTRACT.md, "Hostile and broken input").
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
from typing import Iterator

from ..errors import LimitError, ValidationError, at_node
from ..model.fields import CType, fields_of
from ..model.node import Node
from ..model.scene import Scene


@dataclasses.dataclass(eq=False)
class UnknownNode(Node):
    """A `.hwb` record whose kind id this hwtool does not know, kept verbatim.

    fontTools' DefaultTable for HoloWeb (CONTRACT.md "Preserve by default"):
    the payload is written back byte for byte and the children keep their
    place.  References inside the payload are opaque, so node indices they may
    hold are NOT renumbered; editing the tree around an unknown record can make
    them stale.  Its base components (flags, name) are unused and stay empty.
    """

    kind_id: int = 0
    payload: bytes = b""
    children: list = dataclasses.field(default_factory=list)


_GROUP_KIND: dict[type, bool] = {}
_REF_FIELDS: dict[type, tuple] = {}


def check_unknown(node: UnknownNode, where: str) -> None:
    """An UnknownNode must be writable and read back as itself: a u16 kind id no
    registered kind uses, and a bytes payload."""
    from ..model.node import KINDS_BY_ID
    kind_id = node.kind_id
    if isinstance(kind_id, bool) or not isinstance(kind_id, int) or not 0 <= kind_id <= 0xFFFF:
        raise ValidationError(f"unknown record kind id {kind_id!r} is not a u16",
                              code="HW-E-UNKNOWN-KIND", where=at_node(where))
    if kind_id in KINDS_BY_ID:
        raise ValidationError(f"unknown record kind id {kind_id} is the known kind "
                              f"{KINDS_BY_ID[kind_id].KIND}", code="HW-E-UNKNOWN-KIND",
                              where=at_node(where))
    if not isinstance(node.payload, (bytes, bytearray, memoryview)):
        raise ValidationError(f"unknown record payload must be bytes, not "
                              f"{type(node.payload).__name__}", code="HW-E-UNKNOWN-KIND",
                              where=at_node(where))


def has_children(cls: type) -> bool:
    """Whether a node class is a group kind (declares a CHILDREN component)."""
    cached = _GROUP_KIND.get(cls)
    if cached is None:
        cached = _GROUP_KIND[cls] = (cls is UnknownNode or
                                     any(c.ctype is CType.CHILDREN for _, c in fields_of(cls)))
    return cached


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while a file's nodes are made or walked.

    Building 100,000 nodes otherwise triggers repeated full collections that
    scan every node already built, which costs more than the decoding itself.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def node_label(node: Node) -> str:
    """How error messages name a node: its kind and, when it has one, its name."""
    kind = getattr(node, "KIND", "") or type(node).__name__
    name = getattr(node, "name", "")
    return f"{kind} {name!r}" if name else kind


def preorder(scene: Scene, max_depth: int | None = None) -> list[tuple[Node, int]]:
    """All nodes with their depth (roots at 0), in file order; checks it is a tree.

    Raises ValidationError when a node is reached twice (shared or cyclic
    children) or a child is not a Node, and LimitError past `max_depth`.
    """
    out: list[tuple[Node, int]] = []
    seen: set[int] = set()
    stack: list[tuple[Node, int, str]] = [(r, 0, f"/{i}") for i, r in enumerate(scene.roots)]
    stack.reverse()
    while stack:
        node, depth, path = stack.pop()
        if not isinstance(node, Node):
            raise ValidationError(f"child is a {type(node).__name__}, not a node",
                                  code="HW-E-TREE-NOT-NODE", where=at_node(path))
        key = id(node)
        if key in seen:
            raise ValidationError(f"{node_label(node)} appears twice in the tree (a cycle, or a "
                                  "node shared by two parents; use Prototype/Instance to share)",
                                  code="HW-E-TREE-CYCLE", where=at_node(path))
        if max_depth is not None and depth > max_depth:
            raise LimitError(f"nesting deeper than {max_depth} levels",
                             code="HW-E-LIMIT-DEPTH", where=at_node(path))
        seen.add(key)
        out.append((node, depth))
        kids = getattr(node, "children", None) if has_children(type(node)) else None
        if kids is not None and not isinstance(kids, (list, tuple)):
            raise ValidationError(f"{node_label(node)}: children must be a list of nodes, not "
                                  f"{type(kids).__name__}", code="HW-E-TREE-NOT-NODE",
                                  where=at_node(path))
        if kids:
            for i in range(len(kids) - 1, -1, -1):
                stack.append((kids[i], depth + 1, f"{path}/{i}"))
    return out


def ref_fields(cls: type) -> tuple[tuple[str, bool], ...]:
    """(name, is a list) of the REF and REFS components of a node class."""
    cached = _REF_FIELDS.get(cls)
    if cached is None:
        cached = _REF_FIELDS[cls] = tuple((name, comp.ctype is CType.REFS) for name, comp in fields_of(cls)
                                          if comp.ctype in (CType.REF, CType.REFS))
    return cached


def iter_refs(node: Node) -> Iterator[tuple[str, Node | None]]:
    """(component name, referenced node) for every REF and REFS component of a node."""
    for fname, many in ref_fields(type(node)):
        if many:
            targets = getattr(node, fname)
            if not isinstance(targets, (list, tuple)):
                raise ValidationError(f"{node_label(node)}: {fname} must be a list of nodes, not "
                                      f"{type(targets).__name__}", code="HW-E-REF-TYPE")
            for target in targets:
                yield fname, target
        else:
            yield fname, getattr(node, fname)


def _is_prototype(node: object) -> bool:
    return type(node).__name__ == "Prototype"


def instance_cycle(nodes: list[Node], parents: list[int], index: dict[int, int]) -> tuple[str, int] | None:
    """A description of an instancing cycle and the pre-order index of a Prototype in it, or None
    (spec 9.1: instancing must terminate).

    A Prototype P is in a cycle when its subtree holds an Instance of P
    (directly, or through other prototypes it instances).  `parents[i]` is the
    pre-order index of node i's parent (-1 for roots); `index` maps id(node) to
    its pre-order index.  Linear in the nodes; iterative depth-first search
    with three colours over the prototypes.
    """
    # The nearest enclosing Prototype of every node, in one pre-order pass.
    enclosing = [-1] * len(nodes)
    for i, p in enumerate(parents):
        if p >= 0:
            enclosing[i] = p if _is_prototype(nodes[p]) else enclosing[p]
    uses: dict[int, set[int]] = {}
    for i, node in enumerate(nodes):
        if type(node).__name__ != "Instance" or enclosing[i] < 0:
            continue
        target = getattr(node, "prototype", None)
        if target is not None and _is_prototype(target) and id(target) in index:
            uses.setdefault(enclosing[i], set()).add(index[id(target)])
    white, grey, black = 0, 1, 2
    colour = dict.fromkeys(uses, white)
    for start in sorted(uses):
        if colour.get(start, white) != white:
            continue
        stack = [(start, iter(sorted(uses.get(start, ()))))]
        colour[start] = grey
        while stack:
            here, todo = stack[-1]
            nxt = next(todo, None)
            if nxt is None:
                colour[here] = black
                stack.pop()
                continue
            state = colour.get(nxt, white)
            if state == grey:
                return f"{node_label(nodes[nxt])} instances itself", nxt
            if state == white:
                colour[nxt] = grey
                stack.append((nxt, iter(sorted(uses.get(nxt, ())))))
    return None


def check_references(order: list[tuple[Node, int]]) -> dict[int, int]:
    """Check every reference points into the tree and instancing has no cycle.

    Returns the map id(node) -> pre-order index the serializers use.
    """
    index = {id(node): i for i, (node, _) in enumerate(order)}
    nodes = [node for node, _ in order]
    if not any(ref_fields(type(node)) for node in nodes):
        return index
    parents = parent_indices(order)
    for i, node in enumerate(nodes):
        if not ref_fields(type(node)):
            continue
        for fname, target in iter_refs(node):
            if target is not None and not isinstance(target, Node):
                raise ValidationError(f"{node_label(node)}: {fname} refers to a "
                                      f"{type(target).__name__}, not a node", code="HW-E-REF-TYPE",
                                      where=at_node(str(i)))
            if target is not None and id(target) not in index:
                raise ValidationError(f"{node_label(node)}: {fname} refers to a node that is not "
                                      "in the scene", code="HW-E-REF-OUTSIDE",
                                      where=at_node(str(i)))
    cycle = instance_cycle(nodes, parents, index)
    if cycle:
        raise ValidationError(cycle[0], code="HW-E-REF-CYCLE", where=at_node(str(cycle[1])))
    return index


def parent_indices(order: list[tuple[Node, int]]) -> list[int]:
    """Parent pre-order index of each node of a pre-order listing (-1 for roots)."""
    parents: list[int] = []
    chain: list[int] = []  # chain[d] = index of the current ancestor at depth d
    for i, (_, depth) in enumerate(order):
        del chain[depth:]
        parents.append(chain[-1] if chain else -1)
        chain.append(i)
    return parents

