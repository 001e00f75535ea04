"""HoloWeb scene -> glTF 2.0 (`.glb`, or `.gltf` with a `.bin` beside it).

The node tree comes from `scenetree.export_tree` (see its rules).  Mapping:

- units: vworld centimetres -> metres.  Scaling the whole world by 0.01
  is the same as scaling every translation and every vertex by 0.01 (node
  rotations and uniform scales are untouched), so no extra node is added;
  axes are already glTF's (+Y up, right-handed, spec 4.1);
- geometry: every Geom decoded (spec 12) to float positions, unit normals,
  COLOR_0 and TEXCOORD_0 (v flipped: HoloWeb's (0, 0) is the image's lower
  left, glTF's its upper left), triangles/lines/points as modes 4/1/0;
- materials: Geom color and opacity are the base color factor; the spec-13
  Material maps back to metallic-roughness by inverting the importer's
  mapping (`pbr.py`: diffuse = 1 - 0.4 metallic; shininess = 2 / roughness^4 - 2);
  zero ambient/diffuse/specular is KHR_materials_unlit with the emissive
  color; opacity < 1 is alphaMode BLEND.  Textures keep their original
  image bytes (GIF and other types are re-encoded as PNG, with a warning);
- animation: one clip; each animated node gets LINEAR translation, rotation
  and scale channels keyed at every time its operators bend (exact there,
  and exact between for the piecewise linear HoloWeb paths), over one period
  of looping waveforms; TLoop frames get STEP scale channels (0 = hidden);
  Colorer/Opacator drive their Geoms' base color factor through
  KHR_animation_pointer (each such Geom gets its own material);
- LOD: MSFT_lod on the node showing the finest level, the coarser levels as
  extra nodes outside the scene tree, with MSFT_screencoverage extras at
  the reference 60 degree field of view (`docs/export-mapping.md`);
- instancing: a Prototype's mesh is written once and shared; many still,
  unnamed uses of it under one node become one EXT_mesh_gpu_instancing node
  (`gpu_instancing.py`, Prototype/Instance of spec 9.1);
- lights: KHR_lights_punctual (directional, point, spot); ambient lights
  and switched-off lights have no equivalent and are dropped with a warning;
- cameras: TeleportTargets (and AvatarSouls) as perspective cameras, 60
  degrees vertical field of view (HoloWeb leaves the field of view to the
  display, spec 5.1).

The output is deterministic: fixed key order, no timestamps, float32 data.
"""

from __future__ import annotations

import base64
import json
import math
import struct
from pathlib import Path

import numpy as np

from ..atomic import write_bytes
from ..diagnostics import Diagnostics
from ..model import LightType
from .gpu_instancing import fold_gpu_instances
from .meshdata import as_png, image_mime, mesh_data, sampled_texcoords
from .pbr import metallic_roughness
from .placement import GLTF_RANGE
from .scenetree import (ExportNode, ExportTree, base_color_at, export_recursion, export_tree, keyframe_times,
                        operator_keys, sample_node, visibility_keys)

CM_TO_M = 0.01
CAMERA_YFOV = math.radians(60.0)
CAMERA_ZNEAR = 0.01
GENERATOR = "hwtool"
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
FLOAT, UNSIGNED_SHORT, UNSIGNED_INT = 5126, 5123, 5125
WRAP = {0: 10497, 1: 33071, 2: 33648}          # TextureWrap REPEAT, CLAMP, MIRROR
FILTER = {0: (9728, 9728), 1: (9729, 9729), 2: (9729, 9987)}   # (mag, min)


def write(scene, path, options, diag: Diagnostics) -> dict:
    """Write `scene` at `path` as .glb when its extension says so, else as .gltf (+ .bin);
    returns statistics for the report."""
    if Path(path).suffix.lower() == ".glb":
        return write_glb(scene, path, options, diag)
    return write_gltf(scene, path, options, diag)


def write_glb(scene, path, options, diag: Diagnostics) -> dict:
    """Write `scene` as binary glTF (GLB) at `path`, whatever its extension (``-f glb``;
    ``-`` is standard output)."""
    document, binary, stats = build(scene, diag, getattr(options, "limits", None))
    write_bytes(Path(path), glb_bytes(document, binary))
    return stats


def write_gltf(scene, path, options, diag: Diagnostics) -> dict:
    """Write `scene` as .gltf JSON at `path` with its buffer in a .bin beside it, whatever
    its extension (``-f gltf``); ``-`` writes one self-contained document to standard output,
    the buffer as a data URI."""
    path = Path(path)
    document, binary, stats = build(scene, diag, getattr(options, "limits", None))
    if str(path) == "-":  # .gltf on stdout: one self-contained document
        if binary:
            document["buffers"][0]["uri"] = ("data:application/octet-stream;base64,"
                                             + base64.b64encode(binary).decode("ascii"))
        write_bytes(path, json_bytes(document))
    else:
        if binary:
            bin_name = path.with_suffix(".bin").name
            document["buffers"][0]["uri"] = bin_name
            write_bytes(path.with_name(bin_name), binary)
        write_bytes(path, json_bytes(document))
    return stats


def json_bytes(document: dict) -> bytes:
    return json.dumps(document, ensure_ascii=False, separators=(",", ":"), allow_nan=False).encode("utf-8")


def glb_bytes(document: dict, binary: bytes) -> bytes:
    """GLB container (glTF 2.0 section 4.4): header, JSON chunk, BIN chunk, 4-byte aligned."""
    text = json_bytes(document)
    text += b" " * (-len(text) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary:
        chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def build(scene, diag: Diagnostics, caps=None) -> tuple[dict, bytes, dict]:
    """The glTF JSON document, its binary buffer and statistics; `caps`: the options' Limits."""
    tree = export_tree(scene, diag, GLTF_RANGE, caps)
    instances = fold_gpu_instances(tree)
    writer = _Writer(tree, diag)
    writer.stats["gpu_instances"] = instances
    with export_recursion():
        return writer.run()


class _Writer:
    def __init__(self, tree: ExportTree, diag: Diagnostics):
        self.tree = tree
        self.diag = diag
        self.buffer = bytearray()
        self.doc: dict = {"asset": {"version": "2.0", "generator": GENERATOR}}
        self.lists: dict[str, list] = {k: [] for k in (
            "scenes", "nodes", "meshes", "materials", "textures", "images", "samplers", "accessors",
            "bufferViews", "animations", "cameras")}
        self.lights: list = []
        self.used_extensions: set[str] = set()
        self.meshes: dict = {}
        self.materials: dict = {}
        self.images: dict = {}
        self.samplers: dict = {}
        self.node_index: dict[int, int] = {}
        self.channels: list = []
        self.samplers_anim: list = []
        self.animated_materials: list = []
        self.stats = {"nodes": 0, "meshes": 0, "primitives": 0, "triangles": 0, "materials": 0,
                      "textures": 0, "lights": 0, "cameras": 0, "animated_nodes": 0, "lod_nodes": 0,
                      "instanced_nodes": 0, "gpu_instances": 0}

    # -- buffers
    def view(self, data: bytes, target: int | None = None, stride: int | None = None) -> int:
        self.buffer.extend(b"\0" * (-len(self.buffer) % 4))
        view = {"buffer": 0, "byteOffset": len(self.buffer), "byteLength": len(data)}
        if stride:
            view["byteStride"] = stride
        if target:
            view["target"] = target
        self.buffer.extend(data)
        self.lists["bufferViews"].append(view)
        return len(self.lists["bufferViews"]) - 1

    def accessor(self, array: np.ndarray, kind: str, *, target: int | None = None,
                 bounds: bool = False, component: int = FLOAT, normalized: bool = False) -> int:
        dtype = {FLOAT: "<f4", UNSIGNED_SHORT: "<u2", UNSIGNED_INT: "<u4"}[component]
        data = np.ascontiguousarray(array, dtype=dtype)
        acc = {"bufferView": self.view(data.tobytes(), target), "componentType": component,
               "count": int(len(data)), "type": kind}
        if normalized:
            acc["normalized"] = True
        if bounds and len(data):
            flat = data.reshape(len(data), -1)
            acc["min"] = [_num(v) for v in flat.min(axis=0)]
            acc["max"] = [_num(v) for v in flat.max(axis=0)]
        self.lists["accessors"].append(acc)
        return len(self.lists["accessors"]) - 1

    # -- the run
    def run(self) -> tuple[dict, bytes, dict]:
        scene_nodes = [self.node(n) for n in self.tree.roots]
        scene = {"nodes": scene_nodes}
        if self.tree.name:
            scene["name"] = self.tree.name
        self.lists["scenes"].append(scene)
        self.doc["scene"] = 0
        self.animations()
        for key, items in self.lists.items():
            if items:
                self.doc[key] = items
        if self.lights:
            self.doc.setdefault("extensions", {})["KHR_lights_punctual"] = {"lights": self.lights}
            self.used_extensions.add("KHR_lights_punctual")
        if self.used_extensions:
            self.doc["extensionsUsed"] = sorted(self.used_extensions)
        if "EXT_mesh_gpu_instancing" in self.used_extensions:
            # no fallback: a viewer without it would draw one copy at the node
            self.doc["extensionsRequired"] = ["EXT_mesh_gpu_instancing"]
        if self.buffer:
            self.buffer.extend(b"\0" * (-len(self.buffer) % 4))
            self.doc["buffers"] = [{"byteLength": len(self.buffer)}]
        self.stats["nodes"] = len(self.lists["nodes"])
        self.stats["meshes"] = len(self.lists["meshes"])
        self.stats["materials"] = len(self.lists["materials"])
        self.stats["textures"] = len(self.lists["textures"])
        self.stats["animation_seconds"] = self.tree.clip_length
        return _ordered(self.doc), bytes(self.buffer), self.stats

    def node(self, node: ExportNode) -> int:
        index = len(self.lists["nodes"])
        out: dict = {}
        self.lists["nodes"].append(out)
        self.node_index[id(node)] = index
        if node.name:
            out["name"] = node.name
        g = node.local_genori(0.0) if node.operators else node.transform
        _trs(out, g)
        if node.primitives:
            mesh = self.mesh(node)
            if mesh is not None:
                out["mesh"] = mesh
                if node.instances:
                    out.setdefault("extensions", {})["EXT_mesh_gpu_instancing"] = self.instancing(node)
        if node.light is not None:
            light = self.light(node)
            if light is not None:
                out.setdefault("extensions", {})["KHR_lights_punctual"] = {"light": light}
        if node.camera is not None:
            out["camera"] = self.camera(node)
        children = [self.node(c) for c in node.children]
        if children:
            out["children"] = children
        if node.lod_levels:
            ids = [self.node(level) for level in node.lod_levels]
            out.setdefault("extensions", {})["MSFT_lod"] = {"ids": ids}
            out.setdefault("extras", {})["MSFT_screencoverage"] = self.coverage(node)
            self.used_extensions.add("MSFT_lod")
            self.stats["lod_nodes"] += 1
        return index

    def instancing(self, node: ExportNode) -> dict:
        """EXT_mesh_gpu_instancing attributes: float TRANSLATION (m), ROTATION, SCALE per instance."""
        placed = [g.normalized() for g in node.instances]
        translation = np.array([g.translation for g in placed], dtype=np.float64) * CM_TO_M
        rotation = np.array([g.rotation for g in placed], dtype=np.float64)
        rotation /= np.linalg.norm(rotation, axis=1, keepdims=True)
        scale = np.array([[g.scale] * 3 for g in placed], dtype=np.float64)
        attributes = {"TRANSLATION": self.accessor(translation, "VEC3")}
        if np.any(rotation != (0.0, 0.0, 0.0, 1.0)):
            attributes["ROTATION"] = self.accessor(rotation, "VEC4")
        if np.any(scale != 1.0):
            attributes["SCALE"] = self.accessor(scale, "VEC3")
        self.used_extensions.add("EXT_mesh_gpu_instancing")
        self.stats["instanced_nodes"] += 1
        return {"attributes": attributes}

    # -- meshes
    def mesh(self, node: ExportNode) -> int | None:
        key = node.mesh_key
        if key in self.meshes:
            return self.meshes[key]
        primitives = []
        for prim in node.primitives:
            primitives.extend(self.primitive(prim))
        if not primitives:
            self.meshes[key] = None
            return None
        mesh = {"primitives": primitives}
        if node.mesh_name:
            mesh["name"] = node.mesh_name
        self.lists["meshes"].append(mesh)
        self.meshes[key] = len(self.lists["meshes"]) - 1
        return self.meshes[key]

    def primitive(self, prim) -> list[dict]:
        data = mesh_data(prim.geom)
        if not len(data.positions):
            return []
        attributes = {"POSITION": self.accessor(data.positions * CM_TO_M, "VEC3", target=ARRAY_BUFFER,
                                                bounds=True)}
        if data.normals is not None:
            attributes["NORMAL"] = self.accessor(_unit_f32(data.normals), "VEC3", target=ARRAY_BUFFER)
        if data.texcoords is not None and prim.texture is not None:
            uv = sampled_texcoords(data, prim.texture).copy()
            uv[:, 1] = 1.0 - uv[:, 1]
            attributes["TEXCOORD_0"] = self.accessor(uv, "VEC2", target=ARRAY_BUFFER)
        if data.colors is not None:
            attributes["COLOR_0"] = self.accessor(data.colors, "VEC4" if data.colors.shape[1] == 4 else "VEC3",
                                                  target=ARRAY_BUFFER)
        material = self.material(prim, data)
        out = []
        count = len(data.positions)
        for mode, indices in ((4, data.triangles), (1, data.lines), (0, data.points)):
            if not len(indices):
                continue
            component = UNSIGNED_SHORT if count <= 65535 else UNSIGNED_INT
            p = {"attributes": attributes,
                 "indices": self.accessor(indices.reshape(-1), "SCALAR", target=ELEMENT_ARRAY_BUFFER,
                                          component=component),
                 "mode": mode}
            if material is not None:
                p["material"] = material
            if prim.geom.name:
                p["extras"] = {"name": prim.geom.name}
            out.append(p)
            if mode == 4:
                self.stats["triangles"] += len(indices)
        self.stats["primitives"] += len(out)
        return out

    def material(self, prim, data) -> int | None:
        geom, mat, tex = prim.geom, prim.material, prim.texture
        vertex_colors = data.colors is not None
        animated = bool(prim.color_operators) and not vertex_colors  # vertex colors replace the color
        key = (id(mat), id(tex) if data.texcoords is not None else None, tuple(geom.color), geom.opacity,
               vertex_colors, tuple(id(op) for op in prim.color_operators) if animated else ())
        if key in self.materials:
            return self.materials[key]
        if (mat is None and tex is None and tuple(geom.color) == (1.0, 1.0, 1.0) and geom.opacity >= 1.0
                and not animated):
            self.materials[key] = None
            return None
        r, g, b, opacity = base_color_at(prim, 0.0) if animated else (*geom.color, geom.opacity)
        base = [1.0, 1.0, 1.0] if vertex_colors else [float(r), float(g), float(b)]
        pbr: dict = {"baseColorFactor": [_num(c) for c in base + [float(opacity)]]}
        out: dict = {}
        if mat is not None and mat.name:
            out["name"] = mat.name
        if tex is not None and data.texcoords is not None:
            texture = self.texture(tex)
            if texture is not None:
                pbr["baseColorTexture"] = {"index": texture}
        unlit = mat is not None and not any(mat.ambient) and not any(mat.diffuse) and not any(mat.specular)
        if unlit:
            pbr["baseColorFactor"] = [_num(c) for c in list(mat.emissive) + [float(geom.opacity)]]
            pbr["metallicFactor"] = 0.0
            out.setdefault("extensions", {})["KHR_materials_unlit"] = {}
            self.used_extensions.add("KHR_materials_unlit")
        elif mat is not None:
            metallic, roughness = metallic_roughness(mat)
            pbr["metallicFactor"] = _num(metallic)
            pbr["roughnessFactor"] = _num(roughness)
            if any(mat.emissive):
                out["emissiveFactor"] = [_num(float(np.clip(c, 0, 1))) for c in mat.emissive]
        else:
            pbr["metallicFactor"] = 0.0
        out["pbrMetallicRoughness"] = pbr
        fading = animated and any(op.KIND == "Opacator" for op in prim.color_operators)
        if geom.opacity < 1.0 or fading or (vertex_colors and data.colors.shape[1] == 4):
            out["alphaMode"] = "BLEND"
        self.lists["materials"].append(_ordered(out))
        self.materials[key] = len(self.lists["materials"]) - 1
        if animated and not unlit:
            self.animated_materials.append((self.materials[key], prim))
        return self.materials[key]

    def texture(self, tex) -> int | None:
        if id(tex) in self.images:
            return self.images[id(tex)]
        image: dict = {}
        if tex.name:
            image["name"] = tex.name
        data = bytes(tex.image)
        if data:
            mime = image_mime(data)
            if mime not in ("image/png", "image/jpeg"):
                self.diag.warn("HW-W-EXPORT-IMAGE-REENCODED",
                               f"texture '{tex.name}' ({mime or 'unknown type'}) re-encoded as PNG for glTF")
                try:
                    data, mime = as_png(data), "image/png"
                except Exception:  # Pillow cannot read it: the texture is dropped
                    self.diag.warn("HW-W-EXPORT-DROPPED", f"texture '{tex.name}' is not a readable image; "
                                   f"dropped")
                    self.images[id(tex)] = None
                    return None
            image["bufferView"] = self.view(data)
            image["mimeType"] = mime
        elif tex.uri:
            image["uri"] = tex.uri
        else:
            self.images[id(tex)] = None
            return None
        self.lists["images"].append(image)
        skey = (int(tex.wrap_s), int(tex.wrap_t), int(tex.filter))
        if skey not in self.samplers:
            mag, min_ = FILTER[int(tex.filter)]
            self.lists["samplers"].append({"magFilter": mag, "minFilter": min_,
                                           "wrapS": WRAP[int(tex.wrap_s)], "wrapT": WRAP[int(tex.wrap_t)]})
            self.samplers[skey] = len(self.lists["samplers"]) - 1
        texture = {"sampler": self.samplers[skey], "source": len(self.lists["images"]) - 1}
        if tex.name:
            texture["name"] = tex.name
        self.lists["textures"].append(texture)
        self.images[id(tex)] = len(self.lists["textures"]) - 1
        return self.images[id(tex)]

    # -- lights and cameras
    def light(self, node: ExportNode) -> int | None:
        light = node.light
        if light.light_type == LightType.AMBIENT or not light.enabled:
            what = "ambient" if light.light_type == LightType.AMBIENT else "switched-off"
            self.diag.warn("HW-W-EXPORT-DROPPED", f"{what} light '{light.name}' has no glTF equivalent "
                           f"(KHR_lights_punctual); dropped")
            return None
        color = [float(c) for c in light.color]
        peak = max(color) if max(color) > 0 else 1.0
        out: dict = {}
        if light.name:
            out["name"] = light.name
        out["color"] = [_num(c / peak) for c in color]
        out["intensity"] = _num(peak)
        if light.light_type == LightType.DIRECTIONAL:
            out["type"] = "directional"
        elif light.light_type == LightType.LOCAL:
            out["type"] = "point"
        else:
            out["type"] = "spot"
            outer = float(np.clip(light.angle, 1e-4, math.pi / 2))
            # inverse of the importer's exponent = 128 (1 - inner/outer)^2
            inner = outer * (1.0 - math.sqrt(float(np.clip(light.exponent, 0, 128)) / 128.0))
            out["spot"] = {"innerConeAngle": _num(min(inner, outer * 0.999)), "outerConeAngle": _num(outer)}
        self.lights.append(out)
        self.stats["lights"] += 1
        return len(self.lights) - 1

    def camera(self, node: ExportNode) -> int:
        cam = {"type": "perspective", "perspective": {"yfov": _num(CAMERA_YFOV), "znear": CAMERA_ZNEAR}}
        if node.name:
            cam = {"name": node.name, **cam}
        self.lists["cameras"].append(cam)
        self.stats["cameras"] += 1
        return len(self.lists["cameras"]) - 1

    def coverage(self, node: ExportNode) -> list[float]:
        """Screen coverage per level (finest first), then the culling coverage (MSFT_screencoverage).

        Coverage = the node's bounding-sphere diameter over the view height at
        the level's switch distance, at the reference field of view.
        """
        radius = max(_radius(node), 1e-9)
        d = list(node.lod_distances)
        count = len(node.lod_levels) + 1
        # children 1..count coarsest first; child j is shown beyond distances[j] (0 beyond the end)
        beyond = [d[j] if j < len(d) else 0.0 for j in range(1, count + 1)][::-1]
        cull = d[0] if d else 0.0
        values = []
        for dist in beyond[1:] + [cull]:
            values.append(_num(min(1.0, radius / (dist * math.tan(CAMERA_YFOV / 2))) if dist > 0 else 0.0))
        # coverage must decrease; LOD switching is at the coverage of the next level
        return [max(v, 0.0) for v in values]

    # -- animation
    def animations(self) -> None:
        length = self.tree.clip_length
        if length <= 0:
            return
        for node in self.tree.nodes():
            target = self.node_index.get(id(node))
            if target is None:
                continue
            if node.operators:
                self.transform_channels(node, target, length)
            if node.switch is not None:
                self.visibility_channel(node, target, length)
        for material, prim in self.animated_materials:
            self.color_channel(material, prim, length)
        if self.channels:
            self.lists["animations"].append({"name": "holoweb", "channels": self.channels,
                                             "samplers": self.samplers_anim})

    def transform_channels(self, node: ExportNode, target: int, length: float) -> None:
        keys = keyframe_times(node, length)
        if len(keys) < 2:
            return
        trans, rots, scales = sample_node(node, keys)
        times = self.accessor(np.array([k for k, _ in keys]), "SCALAR", bounds=True)
        moving = {"translation": np.ptp(trans, axis=0).max() > 0,
                  "rotation": np.abs(rots - rots[0]).max() > 0,
                  "scale": np.ptp(scales) > 0}
        self.stats["animated_nodes"] += 1
        for path, values, kind in (("translation", trans * CM_TO_M, "VEC3"), ("rotation", rots, "VEC4"),
                                   ("scale", np.repeat(scales[:, None], 3, axis=1), "VEC3")):
            if not moving[path]:
                continue
            output = self.accessor(values, kind)
            self.samplers_anim.append({"input": times, "interpolation": "LINEAR", "output": output})
            self.channels.append({"sampler": len(self.samplers_anim) - 1,
                                  "target": {"node": target, "path": path}})

    def color_channel(self, material: int, prim, length: float) -> None:
        """Colorer/Opacator as a KHR_animation_pointer channel on the material's base color factor."""
        keys = operator_keys(prim.color_operators, length)
        if len(keys) < 2:
            return
        values = np.array([base_color_at(prim, t) for _, t in keys])
        times = self.accessor(np.array([k for k, _ in keys]), "SCALAR", bounds=True)
        self.samplers_anim.append({"input": times, "interpolation": "LINEAR",
                                   "output": self.accessor(values, "VEC4")})
        pointer = f"/materials/{material}/pbrMetallicRoughness/baseColorFactor"
        self.channels.append({"sampler": len(self.samplers_anim) - 1,
                              "target": {"path": "pointer",
                                         "extensions": {"KHR_animation_pointer": {"pointer": pointer}}}})
        self.used_extensions.add("KHR_animation_pointer")

    def visibility_channel(self, node: ExportNode, target: int, length: float) -> None:
        steps = visibility_keys(node, length)
        if not steps or all(v == steps[0][1] for _, v in steps) and steps[0][1]:
            return
        g = node.transform
        times = self.accessor(np.array([t for t, _ in steps]), "SCALAR", bounds=True)
        values = np.array([[g.scale if v else 0.0] * 3 for _, v in steps])
        output = self.accessor(values, "VEC3")
        self.samplers_anim.append({"input": times, "interpolation": "STEP", "output": output})
        self.channels.append({"sampler": len(self.samplers_anim) - 1,
                              "target": {"node": target, "path": "scale"}})


def _trs(out: dict, g) -> None:
    g = g.normalized()
    if any(g.translation):
        out["translation"] = [_num(v * CM_TO_M) for v in g.translation]
    if tuple(g.rotation) != (0.0, 0.0, 0.0, 1.0):
        q = np.asarray(g.rotation, dtype=np.float64)
        out["rotation"] = [_num(v) for v in q / np.linalg.norm(q)]
    if g.scale != 1.0:
        out["scale"] = [_num(g.scale)] * 3


def _unit_f32(normals: np.ndarray) -> np.ndarray:
    """Normals that are unit length in float32 too (the validator checks within 0.0005)."""
    n = np.asarray(normals, dtype=np.float32).astype(np.float64)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1), [0.0, 0.0, 1.0])


def _radius(node: ExportNode) -> float:
    """Bounding-sphere radius (cm) of the node's finest-level mesh, in the node's frame."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for prim in node.primitives:
        p = mesh_data(prim.geom).positions
        if len(p):
            lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
    if not np.all(np.isfinite(lo)):
        return 1.0
    return 0.5 * float(np.linalg.norm(hi - lo))


def _num(value: float) -> float:
    """A JSON number: the shortest decimal that reads back as the same float32 (finite)."""
    v = float(value)
    return _short(float(np.float32(v))) if math.isfinite(v) else 0.0


def _short(f: float) -> float:
    """The shortest decimal that reads back as the same float32."""
    for digits in range(6, 10):
        candidate = float(f"{f:.{digits}g}")
        if np.float32(candidate) == np.float32(f):
            return candidate
    return f


ORDER = ("asset", "extensionsUsed", "extensionsRequired", "scene", "scenes", "nodes", "meshes",
         "materials", "textures", "images", "samplers", "accessors", "bufferViews", "buffers",
         "animations", "cameras", "extensions", "extras")


def _ordered(doc: dict) -> dict:
    """Top-level keys in a fixed order (byte-identical output for the same scene)."""
    known = {k: doc[k] for k in ORDER if k in doc}
    return {**known, **{k: v for k, v in doc.items() if k not in known}}

