"""A small, independent reader and animation evaluator of glTF 2.0 for tests.

Written from the glTF 2.0 specification (sections 3.6 accessors, 3.5 nodes
and TRS, 3.11 animations with Appendix C interpolation: STEP, LINEAR with
slerp for rotations, CUBICSPLINE with in-tangent / value / out-tangent
triples scaled by the key interval), sharing no code with hwtool.
"""

from __future__ import annotations

import base64
import json
import math
import struct
from pathlib import Path

import numpy as np

COMPONENT = {5120: ("i1", 127.0), 5121: ("u1", 255.0), 5122: ("<i2", 32767.0), 5123: ("<u2", 65535.0),
             5125: ("<u4", None), 5126: ("<f4", None)}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Gltf:
    def __init__(self, path):
        path = Path(path)
        data = path.read_bytes()
        self.base = path.parent
        self.bin = b""
        if data[:4] == b"glTF":
            length = struct.unpack_from("<I", data, 8)[0]
            offset = 12
            while offset < length:
                size, kind = struct.unpack_from("<II", data, offset)
                chunk = data[offset + 8: offset + 8 + size]
                if kind == 0x4E4F534A:
                    self.json = json.loads(chunk.decode("utf-8"))
                elif kind == 0x004E4942:
                    self.bin = chunk
                offset += 8 + size
        else:
            self.json = json.loads(data.decode("utf-8"))
        self.buffers = [self._buffer(b) for b in self.json.get("buffers", [])]

    def _buffer(self, buf) -> bytes:
        uri = buf.get("uri")
        if uri is None:
            return self.bin
        if uri.startswith("data:"):
            return base64.b64decode(uri.split(",", 1)[1])
        return (self.base / uri).read_bytes()

    def view_bytes(self, index: int) -> bytes:
        view = self.json["bufferViews"][index]
        buf = self.buffers[view["buffer"]]
        start = view.get("byteOffset", 0)
        return buf[start:start + view["byteLength"]]

    def accessor(self, index: int) -> np.ndarray:
        acc = self.json["accessors"][index]
        dtype, norm = COMPONENT[acc["componentType"]]
        width = WIDTH[acc["type"]]
        count = acc["count"]
        out = np.zeros((count, width), dtype=np.float64)
        if "bufferView" in acc:
            view = self.json["bufferViews"][acc["bufferView"]]
            raw = self.view_bytes(acc["bufferView"])
            item = np.dtype(dtype).itemsize
            stride = view.get("byteStride", item * width)
            offset = acc.get("byteOffset", 0)
            arr = np.ndarray((count, width), dtype=dtype, buffer=raw, offset=offset,
                             strides=(stride, item)).astype(np.float64)
            if acc.get("normalized") and norm:
                arr = np.maximum(arr / norm, -1.0)
            out = arr
        return out

    # -- scene
    def node_trs(self, i: int):
        node = self.json["nodes"][i]
        if "matrix" in node:
            return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T, None
        t = np.array(node.get("translation", [0, 0, 0]), dtype=np.float64)
        r = np.array(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
        s = np.array(node.get("scale", [1, 1, 1]), dtype=np.float64)
        return None, (t, r, s)

    def parents(self) -> dict[int, int]:
        out = {}
        for i, node in enumerate(self.json.get("nodes", [])):
            for c in node.get("children", []):
                out[c] = i
        return out

    def scene_nodes(self) -> list[int]:
        scene = self.json.get("scene", 0)
        return list(self.json["scenes"][scene]["nodes"])

    def animation_length(self, animation: int = 0) -> float:
        anim = self.json["animations"][animation]
        return max(float(self.accessor(s["input"]).max()) for s in anim["samplers"])

    def world_matrices(self, t: float = 0.0, animation: int | None = 0) -> dict[int, np.ndarray]:
        """World matrix of every node reachable from the scene at time t."""
        overrides: dict[tuple[int, str], np.ndarray] = {}
        anims = self.json.get("animations", [])
        if animation is not None and animation < len(anims):
            anim = anims[animation]
            for ch in anim["channels"]:
                target = ch["target"]
                if "node" not in target:
                    continue
                sampler = anim["samplers"][ch["sampler"]]
                overrides[(target["node"], target["path"])] = self.sample(sampler, target["path"], t)
        out = {}
        stack = [(n, np.eye(4)) for n in self.scene_nodes()]
        while stack:
            i, parent = stack.pop()
            matrix, trs = self.node_trs(i)
            if trs is not None:
                tr, rot, sc = trs
                tr = overrides.get((i, "translation"), tr)
                rot = overrides.get((i, "rotation"), rot)
                sc = overrides.get((i, "scale"), sc)
                matrix = trs_matrix(tr, rot, sc)
            world = parent @ matrix
            out[i] = world
            for c in self.json["nodes"][i].get("children", []):
                stack.append((c, world))
        return out

    def sample(self, sampler: dict, path: str, t: float) -> np.ndarray:
        times = self.accessor(sampler["input"])[:, 0]
        values = self.accessor(sampler["output"])
        mode = sampler.get("interpolation", "LINEAR")
        n = len(times)
        if mode == "CUBICSPLINE":
            values = values.reshape(n, 3, -1)
        if t <= times[0]:
            v = values[0, 1] if mode == "CUBICSPLINE" else values[0]
            return _fix(v, path)
        if t >= times[-1]:
            v = values[-1, 1] if mode == "CUBICSPLINE" else values[-1]
            return _fix(v, path)
        k = int(np.searchsorted(times, t, side="right") - 1)
        t0, t1 = times[k], times[k + 1]
        td = t1 - t0
        u = (t - t0) / td
        if mode == "STEP":
            return _fix(values[k], path)
        if mode == "LINEAR":
            if path == "rotation":
                return slerp(values[k], values[k + 1], u)
            return values[k] * (1 - u) + values[k + 1] * u
        # CUBICSPLINE (Appendix C): p(u) = (2u^3-3u^2+1) v_k + td (u^3-2u^2+u) b_k
        #                                  + (-2u^3+3u^2) v_k+1 + td (u^3-u^2) a_k+1
        vk, bk = values[k, 1], values[k, 2]
        vk1, ak1 = values[k + 1, 1], values[k + 1, 0]
        u2, u3 = u * u, u * u * u
        v = ((2 * u3 - 3 * u2 + 1) * vk + td * (u3 - 2 * u2 + u) * bk
             + (-2 * u3 + 3 * u2) * vk1 + td * (u3 - u2) * ak1)
        return _fix(v, path)

    def instance_matrices(self, i: int) -> list[np.ndarray]:
        """EXT_mesh_gpu_instancing: one TRS matrix per instance of node i (identity without it)."""
        ext = self.json["nodes"][i].get("extensions", {}).get("EXT_mesh_gpu_instancing")
        if ext is None:
            return [np.eye(4)]
        attrs = {k: self.accessor(v) for k, v in ext["attributes"].items()}
        count = len(next(iter(attrs.values())))
        t = attrs.get("TRANSLATION", np.zeros((count, 3)))
        r = attrs.get("ROTATION", np.tile([0.0, 0.0, 0.0, 1.0], (count, 1)))
        s = attrs.get("SCALE", np.ones((count, 3)))
        return [trs_matrix(t[k], r[k], s[k]) for k in range(count)]

    def mesh_world_positions(self, t: float = 0.0) -> list[tuple[int, int, np.ndarray]]:
        """(node, primitive index, world positions) for every drawn primitive (and GPU instance) at time t."""
        out = []
        for i, world in sorted(self.world_matrices(t).items()):
            node = self.json["nodes"][i]
            if "mesh" not in node:
                continue
            for placed in (world @ m for m in self.instance_matrices(i)):
                for k, prim in enumerate(self.json["meshes"][node["mesh"]]["primitives"]):
                    p = self.accessor(prim["attributes"]["POSITION"])
                    out.append((i, k, p @ placed[:3, :3].T + placed[:3, 3]))
        return out


def _fix(v, path):
    v = np.asarray(v, dtype=np.float64)
    if path == "rotation":
        return v / np.linalg.norm(v)
    return v


def slerp(a, b, u):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = float(a @ b)
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        v = a + u * (b - a)
        return v / np.linalg.norm(v)
    theta = math.acos(min(d, 1.0))
    s = math.sin(theta)
    return (math.sin((1 - u) * theta) * a + math.sin(u * theta) * b) / s


def quat_matrix(q):
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def trs_matrix(t, r, s):
    m = np.eye(4)
    m[:3, :3] = quat_matrix(r) * np.asarray(s, dtype=np.float64)[None, :]
    m[:3, 3] = t
    return m


def rotation_angle_degrees(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between the rotation parts of two similarity matrices."""
    ra = a[:3, :3] / np.cbrt(np.linalg.det(a[:3, :3]))
    rb = b[:3, :3] / np.cbrt(np.linalg.det(b[:3, :3]))
    rel = ra.T @ rb
    c = (np.trace(rel) - 1) / 2
    return math.degrees(math.acos(float(np.clip(c, -1, 1))))
