"""Helpers for the glTF importer tests: world transforms of a HoloWeb scene at time t, GLB building."""

from __future__ import annotations

import json
import struct

import numpy as np

from hwtool.model import Flags, GenOri
from hwtool.model import animation as anim
from hwtool.model import children_of

TRANSFORM_KINDS = ("PPath", "RPath", "PRPath", "Scaler")


def ensure_make_geom() -> None:
    """Until the codec area's `hwtool.compress.geom` lands, stand in for `make_geom` with
    `encode_mesh` and the documented Geom transform (translation=center, scale=scale)."""
    import importlib
    import sys
    import types
    try:
        importlib.import_module("hwtool.compress.geom")
        return
    except ImportError:
        pass
    from hwtool.compress.encoder import encode_mesh
    from hwtool.model import Geom

    def make_geom(positions, triangles=None, *, name="", color=(1, 1, 1), opacity=1.0,
                  material_index=0, texture_index=0, **options):
        enc = encode_mesh(positions, triangles, **options)
        return Geom(name=name, transform=GenOri(tuple(enc.center), (0, 0, 0, 1), enc.scale), color=color,
                    opacity=opacity, material_index=material_index, texture_index=texture_index,
                    geometry=enc.geometry)

    module = types.ModuleType("hwtool.compress.geom")
    module.make_geom = make_geom
    sys.modules["hwtool.compress.geom"] = module


def world_transforms(scene, t: float) -> dict[str, np.ndarray]:
    """World 4x4 matrix of every named group at time t, by the model's operator semantics."""
    out: dict[str, np.ndarray] = {}
    stack = [(root, np.eye(4)) for root in scene.roots]
    while stack:
        node, parent = stack.pop()
        kids = children_of(node)
        local = np.eye(4)
        if hasattr(node, "transform") and node.KIND not in ("Prototype",):
            g = node.transform
            if kids and kids[0].KIND in TRANSFORM_KINDS and node.flags & Flags.ELE_ANI_XFORM:
                op = kids[0]
                g = g.compose(anim.operator_transform(op, anim.alpha(op, t)))
            local = g.to_matrix()
        world = parent @ local
        if node.name and node.KIND == "Group" and node.name not in out:
            out[node.name] = world  # preorder: a node's group comes before its mesh's
        if node.KIND != "Prototype":
            stack.extend((c, world) for c in reversed(kids))
    return out


def glb(doc: dict, binary: bytes = b"") -> bytes:
    """A GLB container of a JSON document and a BIN chunk."""
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary:
        chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between the rotation parts of two similarity matrices, degrees."""
    ra = a[:3, :3] / np.cbrt(abs(np.linalg.det(a[:3, :3])))
    rb = b[:3, :3] / np.cbrt(abs(np.linalg.det(b[:3, :3])))
    c = (np.trace(ra.T @ rb) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))))


__all__ = ["ensure_make_geom", "glb", "rotation_angle_deg", "world_transforms"]
