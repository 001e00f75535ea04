"""glTF 2.0 importer (.gltf with external or data-URI buffers, .glb): `read(path, options, diag) -> Scene`.

The file is opened by `gltf_container` (GLB chunks, JSON checked against
pygltflib's typed schema kept as data, buffers and images confined to the input's folder), meshes are
read by `gltf_mesh`, animation by `gltf_animation`; this module maps the
document to a `SourceScene` and hands it to `scenebuild.build_scene`, where
the HoloWeb mapping rules live.  What maps to what is in
docs/import-mapping.md ("glTF").

Malformed input of any kind is a one-line `FormatError` with a JSON pointer
or byte offset; an extension the asset *requires* and hwtool lacks is an
`UnsupportedError` (exit code 4); everything dropped or approximated is a
warning with a stable ``HW-W-GLTF-*`` (or scenebuild ``HW-W-*``) code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import FormatError, HwError, LimitError
from ..options import ConvertOptions
from .gltf_accessors import read_accessor, ref
from .gltf_container import Asset, open_asset, resolve_uri
from .gltf_mesh import Deform, read_primitive, require_supported
from .scenebuild_source import (SourceCamera, SourceLight, SourceMaterial, SourceMesh, SourceNode,
                                SourceScene, SourceTexture)

SUPPORTED_REQUIRED = {"KHR_draco_mesh_compression", "KHR_mesh_quantization", "KHR_materials_unlit",
                      "KHR_texture_transform", "EXT_mesh_gpu_instancing", "KHR_lights_punctual",
                      "MSFT_lod", "KHR_materials_emissive_strength", "KHR_animation_pointer",
                      "KHR_texture_basisu", "EXT_texture_webp"}
HANDLED = SUPPORTED_REQUIRED - {"KHR_texture_basisu", "EXT_texture_webp"}


def read(path: Path, options: ConvertOptions, diag: Diagnostics):
    """Read a glTF/GLB file into a HoloWeb Scene."""
    from .scenebuild import build_scene
    try:
        asset = open_asset(Path(path), options, diag)
        source = to_source(asset, options, diag)
        return build_scene(source, options, diag)
    except HwError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        # a wrongly typed JSON value that slipped past the checks: still the input's fault
        raise FormatError(f"malformed glTF ({type(exc).__name__}: {exc})", code="HW-E-GLTF-SCHEMA") from None


def to_source(asset: Asset, options: ConvertOptions, diag: Diagnostics) -> SourceScene:
    """The glTF document as a format-neutral `SourceScene`."""
    raw = asset.raw
    require_supported(raw, SUPPORTED_REQUIRED)
    ignored = sorted(set(e for e in raw.get("extensionsUsed") or [] if isinstance(e, str)) - HANDLED)
    if ignored:
        diag.warn("HW-W-GLTF-EXTENSION-IGNORED", f"glTF extensions not mapped: {', '.join(ignored)}")
    reader = _Reader(asset, options, diag)
    return reader.scene()


class _Reader:
    def __init__(self, asset: Asset, options: ConvertOptions, diag: Diagnostics):
        self.asset = asset
        self.raw = asset.raw
        self.options = options
        self.diag = diag
        self.nodes_raw = self.raw.get("nodes") or []
        self.meshes: dict[int, tuple[SourceMesh, list[Deform]]] = {}
        self.reported: set = set()
        self.textures: list[SourceTexture] = []
        self.image_texture: dict[tuple, int | None] = {}  # (image, wrap s, wrap t, filter) -> texture
        self.uv_transforms: list[np.ndarray | None] = []
        self.materials = [self._material(i, m) for i, m in enumerate(self.raw.get("materials") or [])]
        self.parents = self._check_graph()

    # -- graph
    def _check_graph(self) -> dict[int, int]:
        """Parent of every node; cycles, shared children and bad references are errors."""
        parents: dict[int, int] = {}
        for i, node in enumerate(self.nodes_raw):
            for c in node.get("children") or []:
                ref(self.nodes_raw, c, "node", f"/nodes/{i}/children")
                if c in parents or c == i:
                    raise FormatError(f"node {c} has more than one parent (or is its own child)",
                                      code="HW-E-GLTF-GRAPH", where=f"/nodes/{i}/children")
                parents[c] = i
        if len(self.nodes_raw) > self.options.limits.max_nodes:
            raise LimitError(f"{len(self.nodes_raw)} nodes exceed the limit", code="HW-E-LIMIT-NODES")
        rooted: set[int] = set()  # nodes whose parent chain is known to end at a root
        for start in range(len(self.nodes_raw)):
            chain, on_chain, n = [], set(), start
            while n in parents and n not in rooted:
                if n in on_chain:
                    raise FormatError("node hierarchy has a cycle", code="HW-E-GLTF-GRAPH",
                                      where=f"/nodes/{n}")
                chain.append(n)
                on_chain.add(n)
                n = parents[n]
            rooted.update(chain)
            rooted.add(n)
        return parents

    def _roots(self) -> list[int]:
        scenes = self.raw.get("scenes") or []
        index = self.raw.get("scene", 0 if scenes else None)
        if index is None:
            return [i for i in range(len(self.nodes_raw)) if i not in self.parents]
        scene = ref(scenes, index, "scene", "/scene")
        if len(scenes) > 1:
            self.diag.warn("HW-W-GLTF-SCENES", f"only scene {index} of {len(scenes)} imported", "/scenes")
        where = f"/scenes/{index}/nodes"
        roots: dict[int, None] = {}
        for r in scene.get("nodes") or []:
            ref(self.nodes_raw, r, "node", where)
            roots[r] = None
        # a root listed twice, or one that is another node's child, would be drawn once per
        # listing: a 2 MB scene listing one node 1,000,000 times made that many copies (glTF
        # 2.0 3.5.2: root nodes are unique and MUST NOT be children)
        if len(roots) < len(scene.get("nodes")):
            self.diag.warn("HW-W-GLTF-SCENE-ROOTS", f"{len(scene['nodes']) - len(roots)} repeated "
                           "root node(s) of the scene drawn once", where)
        below: dict[int, bool] = {}   # node -> whether a listed root is among its ancestors
        for r in roots:
            chain, n = [], self.parents.get(r)
            while n is not None and n not in below and n not in roots:
                chain.append(n)
                n = self.parents.get(n)
            answer = n is not None and (n in roots or below[n])
            below.update((c, answer) for c in chain)
            below[r] = answer
        owned = [r for r in roots if below[r]]
        if owned:
            self.diag.warn("HW-W-GLTF-SCENE-ROOTS", f"{len(owned)} root node(s) of the scene below "
                           f"other roots (first: node {owned[0]}) drawn only there", where)
        return [r for r in roots if not below[r]]

    # -- top level
    def scene(self) -> SourceScene:
        from .gltf_animation import Animator
        roots_idx = self._roots()
        animator = Animator(self, self.options, self.diag)
        src_nodes: dict[int, SourceNode] = {}
        roots = []
        stack = [(i, None) for i in reversed(roots_idx)]
        while stack:
            index, parent = stack.pop()
            node = self._node(index)
            src_nodes[index] = node
            (parent.children if parent is not None else roots).append(node)
            for c in reversed(self.nodes_raw[index].get("children") or []):
                stack.append((c, node))
        self._lods(src_nodes)
        roots.extend(animator.apply(src_nodes, roots_idx))
        asset_info = self.raw.get("asset") or {}
        name = ""
        scenes = self.raw.get("scenes") or []
        if scenes:
            name = scenes[self.raw.get("scene", 0)].get("name") or ""
        return SourceScene(name=name or self.asset.path.stem, roots=roots, materials=self.materials,
                           textures=self.textures, meters_per_unit=1.0, up_axis="Y",
                           clip_name=animator.clip_name, clip_length=animator.clip_length or None,
                           extras={k: v for k, v in (("asset", asset_info.get("extras")),) if v})

    # -- nodes
    def _node(self, index: int) -> SourceNode:
        raw = self.nodes_raw[index]
        where = f"/nodes/{index}"
        node = SourceNode(name=_name(raw.get("name")), matrix=node_matrix(raw, where), path=where,
                          extras=raw.get("extras") or {})
        ext = raw.get("extensions") or {}
        if raw.get("mesh") is not None:
            mesh, _ = self.mesh(raw["mesh"])
            node.mesh = mesh
            inst = ext.get("EXT_mesh_gpu_instancing")
            if isinstance(inst, dict):
                node.instances = self._instances(inst, where)
        if raw.get("camera") is not None:
            node.camera = self._camera(raw["camera"])
        light = (ext.get("KHR_lights_punctual") or {}).get("light") if isinstance(
            ext.get("KHR_lights_punctual"), dict) else None
        if light is not None:
            node.light = self._light(light, where)
        return node

    def _lods(self, src_nodes: dict[int, SourceNode]) -> None:
        """MSFT_lod on nodes: the listed nodes become coarser levels of the node."""
        for index, node in src_nodes.items():
            raw = self.nodes_raw[index]
            lod = (raw.get("extensions") or {}).get("MSFT_lod")
            if not isinstance(lod, dict):
                continue
            levels = []
            for i in lod.get("ids") or []:
                ref(self.nodes_raw, i, "node", f"/nodes/{index}/extensions/MSFT_lod/ids")
                level = src_nodes.get(i) or self._subtree(i)
                if _reaches(level, node):   # the node itself, an ancestor, a LOD chain back: a cycle
                    self.diag.warn("HW-W-GLTF-LOD", f"MSFT_lod level node {i} leads back to node {index} "
                                   "(a cycle); level dropped", f"/nodes/{index}/extensions/MSFT_lod/ids")
                    continue
                levels.append(level)
            node.lod_levels = levels
            cov = (raw.get("extras") or {}).get("MSFT_screencoverage")
            if isinstance(cov, list) and all(isinstance(c, (int, float)) for c in cov):
                node.lod_coverage = [float(c) for c in cov]

    def _subtree(self, index: int) -> SourceNode:
        top = self._node(index)
        stack = [(c, top) for c in self.nodes_raw[index].get("children") or []]
        while stack:
            i, parent = stack.pop()
            child = self._node(i)
            parent.children.append(child)
            stack.extend((c, child) for c in self.nodes_raw[i].get("children") or [])
        return top

    def _instances(self, ext: dict, where: str) -> list[np.ndarray]:
        attrs = ext.get("attributes") or {}
        arrays = {k: read_accessor(self.asset, v, where=where + "/extensions/EXT_mesh_gpu_instancing")
                  for k, v in attrs.items() if k in ("TRANSLATION", "ROTATION", "SCALE")}
        if not arrays:
            return []
        count = len(next(iter(arrays.values())))
        from .scenebuild import trs_matrices
        t = arrays.get("TRANSLATION", np.zeros((count, 3)))
        r = arrays.get("ROTATION", np.tile([0.0, 0, 0, 1], (count, 1)))
        s = arrays.get("SCALE", np.ones((count, 3)))
        if not (len(t) == len(r) == len(s) == count):
            raise FormatError("instancing attributes differ in count", code="HW-E-GLTF-ACCESSOR", where=where)
        return list(trs_matrices(t, r, s))

    # -- meshes
    def mesh(self, index: int) -> tuple[SourceMesh, list[Deform]]:
        """The SourceMesh of glTF mesh `index` (one object per mesh, so reuse is visible)."""
        if index in self.meshes:
            return self.meshes[index]
        raw = ref(self.raw.get("meshes"), index, "mesh", f"/meshes/{index}")
        prims, deforms = [], []
        for j in range(len(raw.get("primitives") or [])):
            prim, deform = read_primitive(self.asset, index, j, self.uv_transforms, self.diag, self.reported)
            prims.append(prim)
            deforms.append(deform)
        mesh = SourceMesh(name=_name(raw.get("name")) or f"mesh{index}", primitives=prims,
                          extras=raw.get("extras") or {})
        self.meshes[index] = (mesh, deforms)
        return self.meshes[index]

    # -- materials and textures
    def _material(self, index: int, raw: dict) -> SourceMaterial:
        pbr = raw.get("pbrMetallicRoughness") or {}
        ext = raw.get("extensions") or {}
        emissive = np.asarray(raw.get("emissiveFactor", [0.0, 0.0, 0.0]), dtype=np.float64)[:3]
        strength = (ext.get("KHR_materials_emissive_strength") or {}).get("emissiveStrength", 1.0)
        mat = SourceMaterial(
            name=_name(raw.get("name")),
            base_color=tuple(float(v) for v in (pbr.get("baseColorFactor") or [1.0, 1.0, 1.0, 1.0])[:4]),
            emissive=tuple(float(v) for v in emissive * float(strength)),
            metallic=float(pbr.get("metallicFactor", 1.0)), roughness=float(pbr.get("roughnessFactor", 1.0)),
            alpha_mode=str(raw.get("alphaMode", "OPAQUE")), alpha_cutoff=float(raw.get("alphaCutoff", 0.5)),
            unlit="KHR_materials_unlit" in ext,
            extras=raw.get("extras") or {})
        if mat.alpha_mode == "MASK":
            self.diag.warn("HW-W-GLTF-ALPHA-MASK", f"alpha cutoff of material '{mat.name or index}' has no "
                           f"HoloWeb equivalent; drawn opaque", f"/materials/{index}")
        tex = pbr.get("baseColorTexture")
        self.uv_transforms.append(None)
        if isinstance(tex, dict) and tex.get("index") is not None:
            mat.texture = self._texture(tex["index"], f"/materials/{index}/pbrMetallicRoughness/baseColorTexture")
            transform = (tex.get("extensions") or {}).get("KHR_texture_transform")
            texcoord = tex.get("texCoord", 0)
            if isinstance(transform, dict):
                self.uv_transforms[-1] = uv_transform(transform)
                texcoord = transform.get("texCoord", texcoord)
            if texcoord != 0:
                self.diag.warn("HW-W-GLTF-TEXCOORD", f"material '{mat.name or index}' samples TEXCOORD_"
                               f"{texcoord}; HoloWeb has one texture coordinate set, TEXCOORD_0 is used",
                               f"/materials/{index}")
        return mat

    def _texture(self, index, where: str) -> int | None:
        tex = ref(self.raw.get("textures"), index, "texture", where)
        source = tex.get("source")
        for key in ("KHR_texture_basisu", "EXT_texture_webp"):
            alt = (tex.get("extensions") or {}).get(key)
            if source is None and isinstance(alt, dict):
                source = alt.get("source")
        if source is None:
            return None
        sampler = ref(self.raw.get("samplers"), tex["sampler"], "sampler", f"/textures/{index}/sampler") \
            if tex.get("sampler") is not None else {}
        wrap = {33071: "clamp", 33648: "mirror"}
        min_filter, mag_filter = sampler.get("minFilter"), sampler.get("magFilter")
        filtering = ("mipmap" if min_filter in (None, 9984, 9985, 9986, 9987) and mag_filter != 9728
                     else "nearest" if mag_filter == 9728 or min_filter == 9728 else "linear")
        wrap_s, wrap_t = wrap.get(sampler.get("wrapS"), "repeat"), wrap.get(sampler.get("wrapT"), "repeat")
        # one texture per image and sampling, not per sampler index: 10,000 samplers of one image
        # made 10,000 copies of its bytes
        key = (source, wrap_s, wrap_t, filtering)
        if key in self.image_texture:
            return self.image_texture[key]
        image = ref(self.raw.get("images"), source, "image", f"/textures/{index}/source")
        iwhere = f"/images/{source}"
        try:
            if image.get("bufferView") is not None:
                view = ref(self.raw.get("bufferViews"), image["bufferView"], "bufferView", iwhere)
                buf = ref(self.asset.buffers, view.get("buffer"), "buffer", iwhere)
                start, length = view.get("byteOffset", 0), view.get("byteLength", 0)
                if start + length > len(buf):
                    raise FormatError("image bufferView runs past its buffer", code="HW-E-GLTF-BUFFERVIEW",
                                      where=iwhere)
                data = bytes(buf[start:start + length])
            else:
                data = resolve_uri(self.asset, image.get("uri"), self.options, iwhere)
        except FormatError as exc:
            if exc.code not in ("HW-E-GLTF-URI-MISSING", "HW-E-GLTF-URI-EXTERNAL", "HW-E-GLTF-URI-REMOTE"):
                raise
            self.diag.warn("HW-W-GLTF-IMAGE-MISSING", f"image {source} not imported: {exc.message}", iwhere)
            self.image_texture[key] = None
            return None
        uri = image.get("uri") if isinstance(image.get("uri"), str) else ""
        uri = "" if uri.startswith("data:") else uri
        self.textures.append(SourceTexture(name=_name(image.get("name")) or uri or f"image{source}",
                                           data=data, mime_type=str(image.get("mimeType") or ""), uri=uri,
                                           wrap_s=wrap_s, wrap_t=wrap_t, filter=filtering))
        self.image_texture[key] = len(self.textures) - 1
        return self.image_texture[key]

    # -- lights and cameras
    def _light(self, index, where: str) -> SourceLight:
        lights = ((self.raw.get("extensions") or {}).get("KHR_lights_punctual") or {}).get("lights")
        raw = ref(lights, index, "light", where + "/extensions/KHR_lights_punctual/light")
        spot = raw.get("spot") or {}
        return SourceLight(name=_name(raw.get("name")), kind=str(raw.get("type", "point")),
                           color=tuple(float(c) for c in (raw.get("color") or [1.0, 1.0, 1.0])[:3]),
                           intensity=float(raw.get("intensity", 1.0)),
                           range=float(raw["range"]) if raw.get("range") is not None else None,
                           inner_cone=float(spot.get("innerConeAngle", 0.0)),
                           outer_cone=float(spot.get("outerConeAngle", math.pi / 4)))

    def _camera(self, index) -> SourceCamera:
        raw = ref(self.raw.get("cameras"), index, "camera", f"/cameras/{index}")
        kind = str(raw.get("type", "perspective"))
        p = raw.get(kind) or {}
        if kind == "orthographic":
            return SourceCamera(name=_name(raw.get("name")), kind=kind, xmag=float(p.get("xmag", 1.0)),
                                ymag=float(p.get("ymag", 1.0)), znear=float(p.get("znear", 0.01)),
                                zfar=float(p["zfar"]) if p.get("zfar") is not None else None)
        return SourceCamera(name=_name(raw.get("name")), kind="perspective", yfov=float(p.get("yfov", 0.8)),
                            aspect=float(p["aspectRatio"]) if p.get("aspectRatio") else None,
                            znear=float(p.get("znear", 0.01)),
                            zfar=float(p["zfar"]) if p.get("zfar") is not None else None)


def node_matrix(raw: dict, where: str) -> np.ndarray:
    """A node's local matrix: `matrix` (column-major) or T * R * S (glTF 2.0 section 3.5.3)."""
    from .scenebuild import trs_matrices
    if raw.get("matrix") is not None:
        m = np.asarray(raw["matrix"], dtype=np.float64)
        if m.shape != (16,) or not np.all(np.isfinite(m)):
            raise FormatError("node matrix is not 16 finite numbers", code="HW-E-GLTF-SCHEMA", where=where)
        return m.reshape(4, 4).T.copy()
    t = np.asarray(raw.get("translation", [0.0, 0.0, 0.0]), dtype=np.float64)
    r = np.asarray(raw.get("rotation", [0.0, 0.0, 0.0, 1.0]), dtype=np.float64)
    s = np.asarray(raw.get("scale", [1.0, 1.0, 1.0]), dtype=np.float64)
    if t.shape != (3,) or r.shape != (4,) or s.shape != (3,) or not (
            np.all(np.isfinite(t)) and np.all(np.isfinite(r)) and np.all(np.isfinite(s))):
        raise FormatError("node translation/rotation/scale malformed", code="HW-E-GLTF-SCHEMA", where=where)
    with np.errstate(all="ignore"):  # huge finite values overflow: checked below, not printed
        m = trs_matrices(t[None], r[None], s[None])[0]
    if not np.all(np.isfinite(m)):
        raise FormatError("node translation/rotation/scale overflow its matrix", code="HW-E-GLTF-SCHEMA",
                          where=where)
    return m


def uv_transform(ext: dict) -> np.ndarray:
    """KHR_texture_transform as a 3x3 matrix on (u, v, 1): translation * rotation * scale."""
    ox, oy = (float(v) for v in (ext.get("offset") or [0.0, 0.0])[:2])
    sx, sy = (float(v) for v in (ext.get("scale") or [1.0, 1.0])[:2])
    r = float(ext.get("rotation", 0.0))
    c, s = math.cos(r), math.sin(r)
    return (np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1.0]]) @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])
            @ np.diag([sx, sy, 1.0]))


def _reaches(start: SourceNode, target: SourceNode) -> bool:
    """Whether `target` is `start` or lies below it, through children and LOD levels."""
    stack, seen = [start], set()
    while stack:
        n = stack.pop()
        if n is target:
            return True
        if id(n) not in seen:
            seen.add(id(n))
            stack.extend(n.children)
            stack.extend(n.lod_levels)
    return False


def _name(value) -> str:
    return value if isinstance(value, str) else ""
