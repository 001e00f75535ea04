"""Small hand-made worlds for the preview tests (built with the model and the codec's make_geom)."""

from __future__ import annotations

import numpy as np

from hwtool.model import GenOri, Group, HRoot, Scene


def quad_arrays(size=10.0):
    """A square in the XY plane facing +Z, centred on the origin."""
    h = size / 2.0
    positions = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    return positions, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)


def box_arrays(size=(10.0, 10.0, 10.0)):
    import trimesh
    box = trimesh.creation.box(size)
    return box.vertices.copy(), box.faces.astype(np.int32)


def sphere_arrays(radius=10.0, subdivisions=3):
    import trimesh
    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return s.vertices.copy(), s.faces.astype(np.int32), s.vertex_normals.copy()


def geom(arrays, **kw):
    from hwtool.compress.geom import make_geom
    return make_geom(arrays[0], arrays[1], **kw)


def world(*children, name="world", position="0, 0, 0") -> Scene:
    return Scene([HRoot(name=name, position=position, children=list(children))])


def placed(node, translation=(0.0, 0.0, 0.0), name=""):
    return Group(name=name, transform=GenOri(translation=translation), children=[node])
