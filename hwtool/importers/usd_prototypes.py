"""A USD prototype as one HoloWeb Prototype, drawn by one Instance per use (spec 9.1).

USD shares geometry through prototypes: the subtree below an instanceable
prim (a native instance), and each prototype of a PointInstancer.  HoloWeb's
counterpart is a Prototype -- a DAG of nodes with a Prototype node root
(spec 9.1) -- that Instances draw.  scenebuild shares a *mesh* used by several
nodes through one Prototype and an Instance at each use, so a USD prototype
maps to one Prototype when its subtree is read as one mesh:

- `prototype_mesh` (a PointInstancer's prototype): a prototype that is only
  transforms over one mesh (each node down to it has one child) is that mesh,
  the transforms folded into each instance's (so a mesh shared elsewhere
  stays one); else the gathered meshes below.
- `gather_meshes` (a native instance's prototype): every mesh of a still subtree (transforms and meshes only:
  no animation, light, camera, baked frames, LOD, instancer or nested native
  instance below the root) gathered into one `SourceMesh` in the root's space,
  each primitive moved by its node's transform relative to the root (baked
  exactly: positions, normals by the inverse transpose, winding when it
  mirrors) and named like its Geom would have been (``<mesh>``, or
  ``<mesh>#<i>`` for a mesh of several primitives).  The gathered mesh is the
  same object for every use of the same meshes, so scenebuild encodes it once.
  A subtree whose only mesh is the root's own is that mesh.
- `collapse_instance_groups`: after the build, a Group that only holds the
  Instance of a shared mesh (the instance prim's or the PointInstancer
  instance's node around it) becomes that Instance, with the group's name and
  transform: one Instance node per use.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model import Flags, Group, Instance, Prototype, Scene, children_of
from .scenebuild import bake_linear
from .scenebuild_source import SourceMesh, SourceNode

_EYE4 = np.eye(4)


def prototype_mesh(root: SourceNode, nested: set[int], cache: dict):
    """(matrix, mesh) drawing a PointInstancer prototype from its instances' placement: the mesh of
    a chain of transforms (their product; an instanceable prim's shared mesh too), or the meshes of
    the root's subtree gathered (the root's matrix); None when the prototype holds more than still
    transforms over meshes (then it is copied per instance).  The root must not animate or carry a
    light or camera: each instance takes its place."""
    if root.tracks or root.light is not None or root.camera is not None:
        return None
    matrix, node = _EYE4, root
    while not (node.tracks or node.light is not None or node.camera is not None or node.baked is not None
               or node.lod_levels or node.instances):
        matrix = matrix @ np.asarray(node.matrix, dtype=np.float64)
        if node.mesh is not None and not node.children:
            return matrix, node.mesh
        if node.mesh is not None or len(node.children) != 1:
            break
        node = node.children[0]
    mesh = gather_meshes(root, root.name, nested, cache)
    return None if mesh is None else (np.asarray(root.matrix, dtype=np.float64), mesh)


def gather_meshes(root: SourceNode, name: str, nested: set[int], cache: dict) -> SourceMesh | None:
    """The meshes of `root`'s subtree as one SourceMesh named `name` (module docstring), in the
    root's space (its own matrix is not applied); None when the subtree is not only still
    transforms over meshes or draws nothing.  `nested`: ids of nodes that are native instances
    (their meshes are shared beyond this prototype); `cache` keeps one gathered mesh per content."""
    if root.baked is not None or root.lod_levels or root.instances:
        return None
    parts: list[tuple[SourceMesh, np.ndarray]] = []
    stack = [(root, _EYE4)]
    while stack:
        node, placed = stack.pop()
        if node is not root:
            if (node.tracks or node.light is not None or node.camera is not None or node.baked is not None
                    or node.lod_levels or node.instances or id(node) in nested):
                return None
            placed = placed @ np.asarray(node.matrix, dtype=np.float64)
        if node.mesh is not None:
            parts.append((node.mesh, placed))
        stack.extend((c, placed) for c in reversed(node.children))
    if not parts or len({id(mesh) for mesh, _ in parts}) < len(parts):
        return None     # nothing drawn, or a mesh drawn twice (gathering would encode it twice)
    if len(parts) == 1 and parts[0][0] is root.mesh:
        return root.mesh
    key = (name, tuple((id(mesh), placed.tobytes()) for mesh, placed in parts))
    if key not in cache:
        primitives = []
        for mesh, placed in parts:
            for i, prim in enumerate(mesh.primitives):
                label = prim.name or (mesh.name if len(mesh.primitives) == 1 else f"{mesh.name}#{i}")
                primitives.append(_placed(dataclasses.replace(prim, name=label), placed))
        cache[key] = SourceMesh(name=name, primitives=primitives)
    return cache[key]


def _placed(prim, matrix: np.ndarray):
    """`prim` moved by the 4x4 `matrix` (the identity leaves its arrays shared)."""
    if np.array_equal(matrix, _EYE4):
        return prim
    moved = bake_linear(prim, matrix[:3, :3])
    return dataclasses.replace(moved, positions=moved.positions + matrix[:3, 3])


def collapse_instance_groups(scene: Scene) -> int:
    """Replace each Group that only holds an Instance of a shared mesh (identity transform, named
    like its Prototype, no arguments) by that Instance with the group's name and transform (spec
    9.1: an Instance is a group node with a transform of its own); returns how many."""
    made = 0
    stack = list(scene.roots)
    while stack:
        node = stack.pop()
        kids = getattr(node, "children", None)
        if not isinstance(kids, list):
            continue
        for i, child in enumerate(kids):
            inner = _drawn_instance(child)
            if inner is not None:
                kids[i] = Instance(name=child.name, flags=Flags(inner.flags | child.flags),
                                   transform=child.transform, prototype=inner.prototype)
                made += 1
            else:
                stack.append(child)
    return made


def _drawn_instance(node):
    """The Instance a plain Group only wraps (what scenebuild makes for a node drawing a shared
    mesh), else None."""
    if type(node) is not Group or node.flags & (Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM | Flags.ELE_ANI_ATTR):
        return None
    kids = children_of(node)
    if len(kids) != 1 or type(kids[0]) is not Instance:
        return None
    inner = kids[0]
    if (not isinstance(inner.prototype, Prototype) or inner.children or not inner.transform.is_identity()
            or inner.name != inner.prototype.name):
        return None
    return inner
