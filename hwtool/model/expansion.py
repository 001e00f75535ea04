"""How many nodes a scene draws once every Instance is expanded (spec 9.1).

A Prototype is stored once however many Instances use it, but exporters and
the preview walk it once per use, so nested prototypes multiply: ten
Instances of a prototype holding ten Instances of the next, nine levels
deep, is a 100-node file that expands to 10^9 nodes ("billion laughs"; the
glTF and OBJ exporters and the preview ran for ever, the USD exporter died
with a SystemError after 2.4 GB).  `check_expansion` counts the expanded
size without expanding -- each node's count is computed once, children
before parents, iteratively -- and refuses a scene past the node cap.
"""

from __future__ import annotations

from ..errors import LimitError
from .groups import Instance
from .node import Node, children_of


def expanded_size(roots: list[Node], cap: int | None = None) -> tuple[int, Node | None]:
    """Nodes drawn with every Instance expanded (its prototype's children under it), and None;
    or, past `cap`, the count of the first node found past it (some number above the cap) and that node.

    A cycle (a prototype instancing itself, which readers refuse) counts once.
    """
    size: dict[int, int] = {}
    for root in roots:
        stack = [(root, False)]
        while stack:
            node, ready = stack.pop()
            key = id(node)
            if key in size and not ready:
                continue
            below = _expanded_children(node)
            if not ready:
                size[key] = 1                      # provisional: a cycle back here counts 1
                stack.append((node, True))
                stack.extend((k, False) for k in below if id(k) not in size)
                continue
            total = 1 + sum(size.get(id(k), 1) for k in below)
            size[key] = total
            if cap is not None and total > cap:
                return total, node
    return sum(size.get(id(r), 1) for r in roots), None


def _expanded_children(node) -> list:
    kids = list(children_of(node))
    if isinstance(node, Instance) and isinstance(node.prototype, Node):
        kids += children_of(node.prototype)
    return [k for k in kids if isinstance(k, Node)]


def check_expansion(roots: list[Node], max_nodes: int) -> None:
    """Raise ``HW-E-LIMIT-NODES`` when expanding the Instances of `roots` passes `max_nodes`."""
    total, node = expanded_size(roots, cap=max_nodes)
    if total > max_nodes:
        label = f"{node.KIND} '{node.name}'" if node is not None else "the scene"
        raise LimitError(f"Instances of nested Prototypes expand to more than {max_nodes:,} nodes "
                         f"({label} alone draws {total:,}); the node cap is Limits.max_nodes",
                         code="HW-E-LIMIT-NODES", where=f"node {label}")
