"""Iterative traversal of a scene's node tree, and node paths (spec 3.1, 3.2).

Nothing here recurses, so a 100,000-deep chain of groups is walked in a loop
(CONTRACT.md: graphs are walked iteratively, with cycle detection).

A node's *path* names it from its root: ``/Root/Arm[2]/Geom``.  Each step is
the node's name, or its kind when it has none; ``[i]`` (its index among its
parent's children, from 0) is added when a sibling has the same label.
Very deep paths are shortened in the middle (``/a/b/.../y/z``, saying how
many steps were left out).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Iterator

from .node import Node, children_of

PATH_HEAD, PATH_TAIL = 8, 24


@dataclass
class Visit:
    """One node reached by `walk`: its parent (None for a root), index and depth (roots 0)."""

    node: Node
    parent: Node | None
    index: int
    depth: int


def walk(roots: list[Node]) -> Iterator[Visit]:
    """Pre-order, depth-first, children in order; each node object at most once.

    A node reached a second time (shared, or a cycle back to an ancestor) is
    not entered again; `Tree` tells the two apart.
    """
    seen: set[int] = set()
    stack = [(r, None, i, 0) for i, r in reversed(list(enumerate(roots)))]
    while stack:
        node, parent, index, depth = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        yield Visit(node, parent, index, depth)
        kids = children_of(node) if isinstance(node, Node) else []
        for i in range(len(kids) - 1, -1, -1):
            stack.append((kids[i], node, i, depth + 1))


def iter_nodes(roots: list[Node]) -> Iterator[Node]:
    """Every node once, pre-order (a convenience over `walk`)."""
    for v in walk(roots):
        yield v.node


class Tree:
    """Parent links of a scene's tree, built in one iterative pass, for paths and lookups.

    `repeats` lists (node, parent, index) for every extra time a node was
    reached as a child: `cycles` are the ones where it is its own ancestor.
    """

    def __init__(self, roots: list[Node]):
        self.roots = list(roots)
        self.parent: dict[int, Node | None] = {}
        self.index: dict[int, int] = {}
        self.depth: dict[int, int] = {}
        self.nodes: list[Node] = []
        self.repeats: list[tuple[Node, Node | None, int]] = []
        self.cycles: list[tuple[Node, Node | None, int]] = []
        self._label_counts: dict[int, Counter] = {}
        on_path: set[int] = set()
        stack: list[tuple] = [("enter", r, None, i, 0) for i, r in reversed(list(enumerate(roots)))]
        while stack:
            action, node, parent, index, depth = stack.pop()
            key = id(node)
            if action == "exit":
                on_path.discard(key)
                continue
            if key in self.parent:
                (self.cycles if key in on_path else self.repeats).append((node, parent, index))
                continue
            self.parent[key], self.index[key], self.depth[key] = parent, index, depth
            self.nodes.append(node)
            kids = children_of(node) if isinstance(node, Node) else []
            if kids:
                on_path.add(key)
                stack.append(("exit", node, None, 0, 0))
                for i in range(len(kids) - 1, -1, -1):
                    stack.append(("enter", kids[i], node, i, depth + 1))

    def __contains__(self, node: Node) -> bool:
        return id(node) in self.parent

    def ancestors(self, node: Node) -> Iterator[Node]:
        """Parent, grandparent, ... up to the root."""
        p = self.parent.get(id(node))
        while p is not None:
            yield p
            p = self.parent.get(id(p))

    def label(self, node: Node, parent: Node | None, index: int) -> str:
        """The node's step in a path: its name or kind, with ``[index]`` if a sibling shares it."""
        label = _label(node)
        key = id(parent)
        counts = self._label_counts.get(key)
        if counts is None:
            siblings = children_of(parent) if parent is not None else self.roots
            counts = self._label_counts[key] = Counter(_label(s) for s in siblings)
        return f"{label}[{index}]" if counts[label] > 1 else label

    def path(self, node: Node) -> str:
        """``/Root/Arm[2]``: the node's path from its root (shortened in the middle when very deep)."""
        steps = []
        current: Node | None = node
        while current is not None:
            key = id(current)
            parent = self.parent.get(key)
            steps.append((current, parent, self.index.get(key, 0)))
            current = parent
        steps.reverse()
        if len(steps) > PATH_HEAD + PATH_TAIL + 1:
            skipped = len(steps) - PATH_HEAD - PATH_TAIL
            labels = ([self.label(*s) for s in steps[:PATH_HEAD]] + [f"...{skipped} more..."]
                      + [self.label(*s) for s in steps[-PATH_TAIL:]])
        else:
            labels = [self.label(*s) for s in steps]
        return "/" + "/".join(labels)


def _label(node) -> str:
    if not isinstance(node, Node):
        return type(node).__name__
    name = node.name if isinstance(node.name, str) else ""
    return name or node.KIND or type(node).__name__
