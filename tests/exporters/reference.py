"""World positions of a HoloWeb scene's drawn Geoms at time t, straight from the model's semantics.

The reference the exporter tests compare against: a plain walk that composes
``group.transform.compose(operator_transform(op, alpha(op, t)))`` (spec 7.3,
`hwtool.model.animation`), shows the finest LOD level (viewer at distance 0)
and the TLoop child of `tloop_index`, draws Prototypes through Instances.
"""

from __future__ import annotations

import numpy as np

from hwtool.model import LOD, Geom, Group, HRoot, Instance, Prototype, TLoop, children_of
from hwtool.model import animation as anim
from hwtool.model.operators import TRANSFORM_OPERATORS


def drawn_geoms(scene, t: float) -> dict[str, list[np.ndarray]]:
    """geom name -> list of world positions (cm) of each drawing of it at time t."""
    out: dict[str, list[np.ndarray]] = {}
    for geom, m in drawings(scene, t):
        local = geom.transform.apply_points(geom.geometry.decode().positions)
        out.setdefault(geom.name, []).append(local @ m[:3, :3].T + m[:3, 3])
    return out


def drawings(scene, t: float | None):
    """(Geom, world 4x4 of the frame it is drawn in) for each drawing of a Geom at time t; at
    rest when t is None (no operator applied, a TLoop's first frame)."""
    stack = [(root, np.eye(4)) for root in scene.roots]
    while stack:
        node, m = stack.pop()
        if isinstance(node, Prototype):
            continue
        if isinstance(node, Geom):
            yield node, m
            continue
        if not isinstance(node, (HRoot, Group, Instance)):
            continue
        kids = list(children_of(node))
        if not isinstance(node, HRoot):
            g = node.transform
            if t is not None and kids and isinstance(kids[0], TRANSFORM_OPERATORS):
                op = kids[0]
                g = g.compose(anim.operator_transform(op, anim.alpha(op, t)))
            m = m @ g.to_matrix()
        if kids and isinstance(kids[0], LOD):
            kids = [kids[anim.lod_child(kids[0].distances, 0.0, len(kids))]]
        elif kids and isinstance(kids[0], TLoop):
            kids = [kids[1 if t is None else anim.tloop_index(anim.alpha(kids[0], t), len(kids))]]
        if isinstance(node, Instance) and node.prototype is not None:
            kids = kids + list(children_of(node.prototype))
        stack.extend((k, m) for k in kids)
