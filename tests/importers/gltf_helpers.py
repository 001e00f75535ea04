"""Helpers for the glTF importer tests: world transforms of a HoloWeb scene at time t, GLB building."""

from __future__ import annotations

import json
import struct

import numpy as np

from hwtool.model import Flags
from hwtool.model import animation as anim
from hwtool.model import children_of

TRANSFORM_KINDS = ("PPath", "RPath", "PRPath", "Scaler")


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




# --- an independent glTF 2.0 animation evaluator (the test oracle) ------------------------

def _accessor(doc, buffers, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {5126: "<f4", 5123: "<u2", 5121: "u1", 5122: "<i2", 5120: "i1", 5125: "<u4"}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
    itemsize = np.dtype(dtype).itemsize
    stride = view.get("byteStride", itemsize * width)
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    rows = [np.frombuffer(buffers[view["buffer"]], dtype=dtype, count=width, offset=start + i * stride)
            for i in range(acc["count"])]
    out = np.array(rows, dtype=np.float64)
    if acc.get("normalized"):
        out = np.maximum(out / np.iinfo(np.dtype(dtype)).max, -1)
    return out


def _sample(times, values, interp, t, path):
    k = len(times)
    if t <= times[0] or k == 1:
        return values[0][1] if interp == "CUBICSPLINE" else values[0]
    if t >= times[-1]:
        return values[-1][1] if interp == "CUBICSPLINE" else values[-1]
    i = int(np.searchsorted(times, t, side="right") - 1)
    td = times[i + 1] - times[i]
    u = (t - times[i]) / td
    if interp == "STEP":
        return values[i]
    if interp == "CUBICSPLINE":
        p0, m0, p1, m1 = values[i][1], values[i][2] * td, values[i + 1][1], values[i + 1][0] * td
        v = (2 * u ** 3 - 3 * u ** 2 + 1) * p0 + (u ** 3 - 2 * u ** 2 + u) * m0 \
            + (-2 * u ** 3 + 3 * u ** 2) * p1 + (u ** 3 - u ** 2) * m1
        return v / np.linalg.norm(v) if path == "rotation" else v
    a, b = values[i], values[i + 1]
    if path != "rotation":
        return a * (1 - u) + b * u
    d = float(a @ b)
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a * (1 - u) + b * u
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - u) * th) * a + np.sin(u * th) * b) / np.sin(th)


def _trs(t, r, s):
    x, y, z, w = r / np.linalg.norm(r)
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = rot * s
    m[:3, 3] = t
    return m


def gltf_world(doc: dict, buffers: list[bytes], clip: int, t: float) -> list[np.ndarray]:
    """World matrix of every node of `doc` at time t of animation `clip`, by the glTF 2.0 rules."""
    trs = []
    for n in doc["nodes"]:
        if "matrix" in n:
            trs.append(np.array(n["matrix"], float).reshape(4, 4).T)
        else:
            trs.append([np.array(n.get("translation", [0, 0, 0]), float),
                        np.array(n.get("rotation", [0, 0, 0, 1]), float),
                        np.array(n.get("scale", [1, 1, 1]), float)])
    if doc.get("animations"):
        anim_ = doc["animations"][clip]
        for ch in anim_["channels"]:
            target = ch["target"]
            if target.get("path") not in ("translation", "rotation", "scale"):
                continue
            s = anim_["samplers"][ch["sampler"]]
            times = _accessor(doc, buffers, s["input"])[:, 0]
            vals = _accessor(doc, buffers, s["output"])
            interp = s.get("interpolation", "LINEAR")
            if interp == "CUBICSPLINE":
                vals = vals.reshape(len(times), 3, -1)
            slot = {"translation": 0, "rotation": 1, "scale": 2}[target["path"]]
            trs[target["node"]][slot] = _sample(times, vals, interp, t, target["path"])
    local = [m if isinstance(m, np.ndarray) else _trs(*m) for m in trs]
    parent = {c: i for i, n in enumerate(doc["nodes"]) for c in n.get("children", [])}
    world = [None] * len(local)
    for i in range(len(local)):
        chain = [i]
        while chain[-1] in parent:
            chain.append(parent[chain[-1]])
        m = np.eye(4)
        for j in reversed(chain):
            m = m @ local[j]
        world[i] = m
    return world
