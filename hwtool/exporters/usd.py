"""HoloWeb scene -> USD (`.usda` text, `.usdc`/`.usd` crate, `.usdz` package) through usd-core.

The node tree comes from `scenetree.export_tree`.  Mapping:

- stage: ``metersPerUnit = 0.01`` and ``upAxis = Y`` -- vworld centimetres,
  +Y up (spec 4.1) need no conversion; `/World` (named after the HRoot when
  it has a name) is the default prim; ``timeCodesPerSecond = 24`` with the
  animation from time code 0 to one period of every loop;
- each node is an Xform with ``translate``, ``orient`` and ``scale`` ops;
  animated nodes carry time samples at every time their operators bend
  (`scenetree.keyframe_times`), so USD's linear interpolation (slerp for
  ``orient``) reproduces the HoloWeb operators exactly;
- each Geom is a Mesh child prim (points, face counts/indices, vertex
  normals, ``displayColor``/``displayOpacity``, ``primvars:st``) bound to a
  UsdPreviewSurface material (diffuse = color x diffuse, metallic/roughness
  as for glTF, emissive; texture images written beside the layer and read
  by a UsdUVTexture); lines become BasisCurves, points Points; a Colorer /
  Opacator becomes time samples of ``displayColor`` / ``displayOpacity``;
- a shared mesh (Prototype/Instance, spec 9.1: the Prototype's Geoms, one Mesh
  each) is written once under `/World/Prototypes` (a ``class`` prim) and
  referenced by each use, marked instanceable; an Instance that draws nothing
  else is that instanceable prim itself (its name and xform ops), which the
  USD importer reads back as one Instance of one Prototype;
- a Prototype of groups (animated groups, TLoop frames, LOD, nested
  instances: what the exporters' tree expands per use) is written once the
  same way, its content under its class prim, and each Instance drawing only
  it is an instanceable prim referencing it with the Instance's name and xform
  ops (animated ones too), so .hwb -> USD -> .hwb keeps one Prototype and its
  Instances; a use with more of its own (arguments, a light, further
  children) is written expanded;
- still uses of one Prototype side by side (the runs `gpu_instancing` folds
  for glTF's EXT_mesh_gpu_instancing, named uses included) become one
  PointInstancer (spec 9.1): its prototype a child prim referencing that
  class (instanceable, so the mesh stays written once), ``protoIndices``,
  ``positions``, ``orientations`` (quath, and the exact ``orientationsf``
  where usd-core has it), ``scales``; names of named uses in
  ``customData["holoweb:instanceNames"]`` ("" for anonymous ones), which the
  USD importer gives back to each instance;
- an LOD node gets a variant set ``LOD`` with one variant per level,
  finest ``LOD0`` selected (the importer's convention), distances kept in
  ``customData``;
- lights: directional -> DistantLight, local -> SphereLight (treatAsPoint),
  spot -> SphereLight with ShapingAPI (cone angle in degrees, focus = the spot
  exponent), ambient -> DomeLight; switched-off lights are written invisible;
- cameras: Camera prims with a 60 degree vertical field of view.

Output is written atomically (the layer is exported to a temporary name in
the target folder and renamed), deterministically (no timestamps, sorted
data as usd-core writes it).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np

from ..atomic import write_bytes
from ..diagnostics import Diagnostics
from ..errors import HwIOError
from ..model import LightType
from .gpu_instancing import fold_gpu_instances
from .meshdata import ImageFiles, mesh_data, sampled_texcoords
from .pbr import metallic_roughness
from .scenetree import (ExportNode, base_color_at, export_recursion, export_tree, keyframe_times, operator_keys,
                        sample_node, visibility_keys)

TIME_CODES_PER_SECOND = 24.0
_WRAPS = {0: "repeat", 1: "clamp", 2: "mirror"}   # model TextureWrap -> UsdUVTexture wrapS/wrapT
FOCAL_LENGTH = 20.0      # with the aperture below: 60 degrees vertical field of view
CAMERA_FOV = math.radians(60.0)


def write(scene, path, options, diag: Diagnostics) -> dict:
    """Write `scene` as a USD layer at `path` (.usda text, .usdc/.usd binary, .usdz package)."""
    from pxr import Sdf, Usd, UsdGeom

    path = Path(path)
    tree = export_tree(scene, diag, caps=getattr(options, "limits", None))
    fold_gpu_instances(tree, named=True)
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetTimeCodesPerSecond(TIME_CODES_PER_SECOND)
    stage.SetFramesPerSecond(TIME_CODES_PER_SECOND)
    writer = _UsdWriter(stage, path, diag, tree.clip_length)
    root_name = _identifier(tree.name) if tree.name else "World"
    world = UsdGeom.Xform.Define(stage, Sdf.Path(f"/{root_name}"))
    stage.SetDefaultPrim(world.GetPrim())
    writer.root = world.GetPath()
    names: dict[str, int] = {}
    with export_recursion():
        for node in tree.roots:
            writer.node(node, world.GetPath(), names)
    if tree.clip_length > 0:
        stage.SetStartTimeCode(0.0)
        stage.SetEndTimeCode(tree.clip_length * TIME_CODES_PER_SECOND)
    layer = stage.GetRootLayer()
    if path.suffix.lower() == ".usdz":
        _export_package(layer, path, writer.images.files)
        return writer.stats
    for target, data in writer.images.files:
        write_bytes(target, data)
    if path.suffix.lower() == ".usda":
        text = layer.ExportToString()
        write_bytes(path, text.encode("utf-8"))
    else:
        _export_binary(layer, path)
    return writer.stats


def _export_binary(layer, path: Path) -> None:
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".usdc", dir=directory)
    os.close(fd)
    try:
        if not layer.Export(tmp, args={"format": "usdc"}):
            raise HwIOError("usd-core could not write the layer", code="HW-E-IO-WRITE", file=str(path))
        with open(tmp, "rb") as handle:
            data = handle.read()
    finally:
        try:
            os.unlink(tmp)
        except OSError:
            pass
    write_bytes(path, data)


def _export_package(layer, path: Path, images: list) -> None:
    """A `.usdz` package (USD's zip of a root layer and its assets): the layer as crate,
    first, then the texture images under the names the layer gives them (beside it), built
    in a scratch folder and written atomically, with the zip's times removed
    (`_without_times`) so the bytes are the same in every run."""
    import shutil

    from pxr import Sdf

    directory = path.parent if str(path.parent) else Path(".")
    scratch = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=directory))
    try:
        root = scratch / f"{path.stem}.usdc"
        if not layer.Export(str(root), args={"format": "usdc"}):
            raise HwIOError("usd-core could not write the layer", code="HW-E-IO-WRITE", file=str(path))
        package = Sdf.ZipFileWriter.CreateNew(str(scratch / "package.usdz"))
        package.AddFile(str(root), root.name)
        for target, data in images:
            (scratch / target.name).write_bytes(data)
            package.AddFile(str(scratch / target.name), target.name)
        package.Save()
        data = _without_times((scratch / "package.usdz").read_bytes())
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    write_bytes(path, data)


_DOS_EPOCH = (0, 0x21)   # 00:00:00, 1980-01-01: zip's earliest time and date


def _without_times(data: bytes) -> bytes:
    """The zip with every entry's modification time set to zip's epoch (usd-core stamps the
    time of writing; CONTRACT.md: no timestamps in outputs).  Stored entries only, as usdz
    has them, so no checksum covers the fields."""
    import struct

    out = bytearray(data)
    end = data.rfind(b"PK\x05\x06")
    count, _, offset = struct.unpack_from("<HII", data, end + 10)
    for _ in range(count):
        if data[offset:offset + 4] != b"PK\x01\x02":
            raise HwIOError("usd-core wrote an unreadable .usdz", code="HW-E-IO-WRITE")
        struct.pack_into("<HH", out, offset + 12, *_DOS_EPOCH)
        local = struct.unpack_from("<I", data, offset + 42)[0]
        struct.pack_into("<HH", out, local + 10, *_DOS_EPOCH)
        name, extra, comment = struct.unpack_from("<HHH", data, offset + 28)
        offset += 46 + name + extra + comment
    return bytes(out)


def _fits_float(node: ExportNode) -> bool:
    """Whether the node's instance translations and scales survive float32 (PointInstancer arrays)."""
    values = np.array([[*g.translation, g.scale] for g in node.instances], dtype=np.float64)
    return bool(np.all(np.abs(values) < 1e38))


def _is_plain_use(node: ExportNode) -> bool:
    """Whether the node is an Instance that only draws its Prototype's shared mesh: its prim is then
    the instanceable reference itself (with the instance's name and transform), which the USD
    importer reads back as that one Instance (spec 9.1)."""
    from ..model import Instance

    return (isinstance(node.source, Instance) and isinstance(node.mesh_key, tuple)
            and node.mesh_key[:1] == ("prototype",) and not (node.children or node.light or node.camera
                                                           or node.lod_levels or node.instances))


def _identifier(name: str) -> str:
    from pxr import Tf

    ident = Tf.MakeValidIdentifier(name or "node")
    return ident or "node"


def _unique(name: str, taken: dict[str, int]) -> str:
    """A valid identifier from `name` not yet in `taken` (the names of one parent's children):
    the name itself, else ``<name>_<k>`` with the smallest free k.  `taken` maps each name to the
    next k worth trying, so a thousand siblings named alike cost linear time, not quadratic."""
    base = _identifier(name)
    if base not in taken:
        taken[base] = 1
        return base
    k = taken[base]
    while f"{base}_{k}" in taken:
        k += 1
    taken[base] = k + 1
    out = f"{base}_{k}"
    taken[out] = 1
    return out


class _UsdWriter:
    def __init__(self, stage, path: Path, diag: Diagnostics, clip_length: float):
        self.stage = stage
        self.path = path
        self.diag = diag
        self.length = clip_length
        self.root = None
        self.materials: dict = {}
        self.images = ImageFiles(path, prefix="./")
        self.prototypes: dict = {}
        self.prototype_names: dict[str, int] = {}
        self.material_names: dict[str, int] = {}
        self.stats = {"prims": 0, "meshes": 0, "triangles": 0, "lights": 0, "cameras": 0,
                      "materials": 0, "animated_xforms": 0, "lod_variant_sets": 0,
                      "point_instancers": 0, "point_instances": 0}

    # -- hierarchy
    def node(self, node: ExportNode, parent, names: dict[str, int]):
        from pxr import UsdGeom

        if node.camera is not None and not node.children and not node.primitives:
            prim_path = parent.AppendChild(_unique(node.name, names))
            self.camera(node, prim_path)
            return
        if node.light is not None and not node.children and not node.primitives:
            prim_path = parent.AppendChild(_unique(node.name, names))
            self.light(node, prim_path)
            return
        prim_path = parent.AppendChild(_unique(node.name, names))
        if node.instances and _fits_float(node) and not (node.children or node.light or node.camera):
            xform = self.point_instancer(node, prim_path)   # the node is its instancer
        elif _is_plain_use(node):
            xform = UsdGeom.Xformable(self.shared_use(node, prim_path))   # the node is the reference
        elif node.shared_prototype() is not None:
            xform = UsdGeom.Xformable(self.shared_content_use(node, prim_path))
        else:
            xform = UsdGeom.Xform.Define(self.stage, prim_path)
        self.stats["prims"] += 1
        self.xform_ops(xform, node)
        child_names: dict[str, int] = {}
        if node.lod_levels:
            self.lod(node, xform, child_names)
        elif xform.GetPrim().GetTypeName() != "PointInstancer" and not xform.GetPrim().IsInstance():
            self.content(node, prim_path, child_names)
        if node.switch is not None:
            attr = xform.CreateVisibilityAttr()
            for t, shown in visibility_keys(node, self.length):
                attr.Set(UsdGeom.Tokens.inherited if shown else UsdGeom.Tokens.invisible,
                         t * TIME_CODES_PER_SECOND)

    def content(self, node: ExportNode, prim_path, names: dict[str, int]) -> None:
        if node.instances and _fits_float(node):
            self.point_instancer(node, prim_path.AppendChild(_unique(node.mesh_name or "instances", names)))
        elif node.instances:
            self.instance_xforms(node, prim_path, names)
        elif node.primitives:
            self.mesh_use(node, prim_path, names)
        if node.light is not None:
            name = node.light.name or f"{node.name}_light"
            self.light(node, prim_path.AppendChild(_unique(name, names)), own=False)
        if node.camera is not None:
            name = node.camera.name or f"{node.name}_camera"
            self.camera(node, prim_path.AppendChild(_unique(name, names)), own=False)
        for child in node.children:
            self.node(child, prim_path, names)

    def xform_ops(self, xform, node: ExportNode) -> None:
        from pxr import Gf, UsdGeom

        g = node.transform.normalized() if not node.operators else node.local_genori(0.0).normalized()
        translate = xform.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble)
        orient = xform.AddOrientOp(UsdGeom.XformOp.PrecisionFloat)
        scale = xform.AddScaleOp(UsdGeom.XformOp.PrecisionDouble)
        if node.operators and self.length > 0:
            keys = keyframe_times(node, self.length)
            trans, rots, scales = sample_node(node, keys)
            for (t, _), p, q, s in zip(keys, trans, rots, scales):
                code = t * TIME_CODES_PER_SECOND
                translate.Set(Gf.Vec3d(*map(float, p)), code)
                orient.Set(Gf.Quatf(float(q[3]), float(q[0]), float(q[1]), float(q[2])), code)
                scale.Set(Gf.Vec3d(float(s), float(s), float(s)), code)
            self.stats["animated_xforms"] += 1
            return
        translate.Set(Gf.Vec3d(*g.translation))
        x, y, z, w = g.rotation
        orient.Set(Gf.Quatf(float(w), float(x), float(y), float(z)))
        scale.Set(Gf.Vec3d(g.scale, g.scale, g.scale))

    def lod(self, node: ExportNode, xform, names: dict[str, int]) -> None:
        from pxr import Vt

        prim = xform.GetPrim()
        vset = prim.GetVariantSets().AddVariantSet("LOD")
        levels = [node] + list(node.lod_levels)
        for k, level in enumerate(levels):
            vset.AddVariant(f"LOD{k}")
        for k, level in enumerate(levels):
            vset.SetVariantSelection(f"LOD{k}")
            with vset.GetVariantEditContext():
                level_names = dict(names)
                if k == 0:
                    self.content(level, prim.GetPath(), level_names)
                else:
                    self.node(level, prim.GetPath(), level_names)
        vset.SetVariantSelection("LOD0")
        prim.SetCustomDataByKey("holoweb:lodDistances",
                                Vt.DoubleArray([float(d) for d in node.lod_distances]))
        self.stats["lod_variant_sets"] += 1

    # -- meshes
    def mesh_use(self, node: ExportNode, prim_path, names: dict[str, int]) -> None:
        shared = isinstance(node.mesh_key, tuple) and node.mesh_key[:1] == ("prototype",)
        if not shared:
            self.mesh_prims(node, prim_path, names)
            return
        self.shared_use(node, prim_path.AppendChild(_unique(node.mesh_name or "mesh", names)))

    def shared_use(self, node: ExportNode, prim_path):
        """An instanceable prim at `prim_path` referencing the node's shared mesh, written once
        under `/<root>/Prototypes` (a class prim)."""
        proto = self.prototypes.get(node.mesh_key)
        if proto is None:
            proto = self.prototype_prim(node.mesh_name or "mesh")
            self.mesh_prims(node, proto, {})
            self.prototypes[node.mesh_key] = proto
        return self.instanceable(prim_path, proto)

    def shared_content_use(self, node: ExportNode, prim_path):
        """An instanceable prim at `prim_path` referencing a Prototype of groups (spec 9.1), its
        content -- animated groups, meshes, nested uses -- written once under `/<root>/Prototypes`
        from the first use (every use expands the same nodes); the use keeps its own name and xform
        ops.  The USD importer reads the uses back as Instances of one Prototype."""
        source = node.shared_prototype()
        key = ("content", id(source))
        proto = self.prototypes.get(key)
        if proto is None:
            proto = self.prototype_prim(source.name or node.name)
            self.prototypes[key] = proto
            self.content(node, proto, {})
        return self.instanceable(prim_path, proto)

    def prototype_prim(self, name: str):
        """A new Xform for one prototype under `/<root>/Prototypes` (a class prim: not drawn)."""
        base = self.root.AppendChild("Prototypes")
        if not self.stage.GetPrimAtPath(base):
            self.stage.CreateClassPrim(base)
        proto = base.AppendChild(_unique(name, self.prototype_names))
        self.stage.DefinePrim(proto, "Xform")
        return proto

    def instanceable(self, prim_path, proto):
        from pxr import Sdf

        holder = self.stage.DefinePrim(prim_path, "Xform")
        holder.GetReferences().AddInternalReference(Sdf.Path(proto))
        holder.SetInstanceable(True)
        return holder

    def point_instancer(self, node: ExportNode, prim_path):
        """The node's GPU instances as a PointInstancer at `prim_path` (module docstring)."""
        from pxr import UsdGeom, Vt

        instancer = UsdGeom.PointInstancer.Define(self.stage, prim_path)
        scope = UsdGeom.Scope.Define(self.stage, prim_path.AppendChild("Prototypes"))
        proto = self.shared_use(node, scope.GetPath().AppendChild(_identifier(node.mesh_name or "mesh")))
        instancer.CreatePrototypesRel().SetTargets([proto.GetPath()])
        placed = [g.normalized() for g in node.instances]
        count = len(placed)
        rotations = np.array([g.rotation for g in placed], dtype=np.float64).reshape(count, 4)
        rotations /= np.linalg.norm(rotations, axis=1, keepdims=True)
        instancer.CreateProtoIndicesAttr(Vt.IntArray.FromNumpy(np.zeros(count, dtype=np.int32)))
        instancer.CreatePositionsAttr(Vt.Vec3fArray.FromNumpy(
            np.array([g.translation for g in placed], dtype=np.float32).reshape(count, 3)))
        # Gf quaternions lie in memory as (x, y, z, w), HoloWeb's order (spec 4.2)
        instancer.CreateOrientationsAttr(Vt.QuathArray.FromNumpy(rotations.astype(np.float16)))
        if hasattr(instancer, "CreateOrientationsfAttr"):   # newer usd-core: float, preferred when authored
            instancer.CreateOrientationsfAttr(Vt.QuatfArray.FromNumpy(rotations.astype(np.float32)))
        instancer.CreateScalesAttr(Vt.Vec3fArray.FromNumpy(
            np.repeat(np.array([g.scale for g in placed], dtype=np.float32), 3).reshape(count, 3)))
        if any(node.instance_names):
            instancer.GetPrim().SetCustomDataByKey("holoweb:instanceNames",
                                                   Vt.StringArray(list(node.instance_names)))
        self.stats["point_instancers"] += 1
        self.stats["point_instances"] += count
        return instancer

    def instance_xforms(self, node: ExportNode, prim_path, names: dict[str, int]) -> None:
        """Instances placed beyond float range (a PointInstancer's positions are float): an Xform
        (double ops) per instance around a reference to the shared mesh."""
        from pxr import UsdGeom

        for k, (g, name) in enumerate(zip(node.instances, node.instance_names)):
            xform = UsdGeom.Xform.Define(self.stage, prim_path.AppendChild(
                _unique(name or f"{node.mesh_name or 'mesh'}_{k}", names)))
            self.xform_ops(xform, ExportNode(name, g))
            self.shared_use(node, xform.GetPath().AppendChild(_identifier(node.mesh_name or "mesh")))

    def mesh_prims(self, node: ExportNode, prim_path, names: dict[str, int]) -> None:
        from pxr import UsdGeom, Vt

        for prim in node.primitives:
            data = mesh_data(prim.geom)
            if not len(data.positions):
                continue
            name = _unique(prim.geom.name or node.mesh_name or "mesh", names)
            points = Vt.Vec3fArray.FromNumpy(np.asarray(data.positions, dtype=np.float32))
            gprims = []
            if len(data.triangles):
                mesh = UsdGeom.Mesh.Define(self.stage, prim_path.AppendChild(name))
                mesh.CreatePointsAttr(points)
                mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(
                    np.full(len(data.triangles), 3, dtype=np.int32)))
                mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(
                    np.asarray(data.triangles, dtype=np.int32).reshape(-1)))
                mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
                if data.normals is not None:
                    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(data.normals, np.float32)))
                    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
                gprims.append((mesh, None))
                self.stats["meshes"] += 1
                self.stats["triangles"] += len(data.triangles)
            if len(data.lines):
                curves = UsdGeom.BasisCurves.Define(self.stage, prim_path.AppendChild(
                    _unique(name + "_lines", names)))
                seg = np.asarray(data.lines, dtype=np.int64)
                curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(data.positions[seg.reshape(-1)],
                                                                           dtype=np.float32)))
                curves.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(seg), 2, np.int32)))
                curves.CreateTypeAttr(UsdGeom.Tokens.linear)
                gprims.append((curves, seg.reshape(-1)))
            if len(data.points):
                pts = UsdGeom.Points.Define(self.stage, prim_path.AppendChild(_unique(name + "_points", names)))
                pts.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(
                    np.asarray(data.positions[np.asarray(data.points)], dtype=np.float32)))
                gprims.append((pts, np.asarray(data.points)))
            for gprim, order in gprims:
                self.appearance(gprim, prim, data, order)

    def appearance(self, gprim, prim, data, order=None) -> None:
        """displayColor/displayOpacity, st and the material of one gprim; `order`: which of the
        Geom's vertices the gprim's points are (lines and points are written vertex by vertex;
        None: a Mesh, in the Geom's own order, the only kind with texture coordinates)."""
        from pxr import Gf, Sdf, UsdGeom, UsdShade, Vt

        api = UsdGeom.PrimvarsAPI(gprim)
        geom = prim.geom
        if data.colors is not None:
            colors = data.colors if order is None else data.colors[order]
            gprim.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set(
                Vt.Vec3fArray.FromNumpy(np.asarray(colors[:, :3], np.float32)))
            if colors.shape[1] == 4:
                gprim.CreateDisplayOpacityPrimvar(UsdGeom.Tokens.vertex).Set(
                    Vt.FloatArray.FromNumpy(np.asarray(colors[:, 3], np.float32)))
        elif prim.color_operators and self.length > 0:
            # Colorer/Opacator: displayColor/displayOpacity time samples (the USD importer reads them back)
            color = gprim.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant)
            opacity = gprim.CreateDisplayOpacityPrimvar(UsdGeom.Tokens.constant)
            for t, sample in operator_keys(prim.color_operators, self.length):
                r, g, b, a = base_color_at(prim, sample)
                code = t * TIME_CODES_PER_SECOND
                color.Set([Gf.Vec3f(r, g, b)], code)
                opacity.Set([a], code)
        else:
            gprim.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set([Gf.Vec3f(*map(float, geom.color))])
            if geom.opacity < 1.0:
                gprim.CreateDisplayOpacityPrimvar(UsdGeom.Tokens.constant).Set([float(geom.opacity)])
        if data.texcoords is not None and order is None:
            api.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(
                Vt.Vec2fArray.FromNumpy(np.asarray(sampled_texcoords(data, prim.texture), np.float32)))
        material = self.material(prim, data)
        if material is not None:
            UsdShade.MaterialBindingAPI.Apply(gprim.GetPrim()).Bind(material)

    def material(self, prim, data):
        from pxr import Gf, Sdf, UsdShade

        geom, mat, tex = prim.geom, prim.material, prim.texture
        tex = tex if data.texcoords is not None else None
        key = (id(mat), id(tex), tuple(geom.color), geom.opacity, data.colors is not None)
        if key in self.materials:
            return self.materials[key]
        if mat is None and tex is None:
            self.materials[key] = None
            return None
        looks = self.root.AppendChild("Looks")
        name = _unique(mat.name if mat is not None and mat.name else "material", self.material_names)
        material = UsdShade.Material.Define(self.stage, looks.AppendChild(name))
        shader = UsdShade.Shader.Define(self.stage, material.GetPath().AppendChild("PreviewSurface"))
        shader.CreateIdAttr("UsdPreviewSurface")
        color = np.asarray(geom.color, dtype=np.float64)
        if mat is not None:
            # PreviewSurface's diffuseColor is the base color (metals included); `metallic` says the rest
            diffuse = color
            metallic, roughness = metallic_roughness(mat)
            shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(metallic)
            shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
            shader.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*map(float, mat.emissive)))
        else:
            diffuse = color
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*map(float, diffuse)))
        shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(float(geom.opacity))
        if tex is not None:
            file_name = self.images.name(tex)
            if file_name:
                reader = UsdShade.Shader.Define(self.stage, material.GetPath().AppendChild("stReader"))
                reader.CreateIdAttr("UsdPrimvarReader_float2")
                reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
                texture = UsdShade.Shader.Define(self.stage, material.GetPath().AppendChild("Texture"))
                texture.CreateIdAttr("UsdUVTexture")
                texture.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file_name)
                for axis, wrap in (("S", tex.wrap_s), ("T", tex.wrap_t)):
                    texture.CreateInput(f"wrap{axis}", Sdf.ValueTypeNames.Token).Set(_WRAPS.get(int(wrap), "repeat"))
                texture.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
                    reader.ConnectableAPI(), "result")
                texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
                shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
                    texture.ConnectableAPI(), "rgb")
        material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        self.materials[key] = material
        self.stats["materials"] += 1
        return material

    def light(self, node: ExportNode, prim_path, own: bool = True) -> None:
        from pxr import Gf, UsdGeom, UsdLux

        light = node.light
        kind = light.light_type
        if kind == LightType.DIRECTIONAL:
            usd = UsdLux.DistantLight.Define(self.stage, prim_path)
        elif kind == LightType.AMBIENT:
            usd = UsdLux.DomeLight.Define(self.stage, prim_path)
        else:
            usd = UsdLux.SphereLight.Define(self.stage, prim_path)
            usd.CreateTreatAsPointAttr(True)
            usd.CreateRadiusAttr(0.0)
            if kind == LightType.SPOT:
                shaping = UsdLux.ShapingAPI.Apply(usd.GetPrim())
                shaping.CreateShapingConeAngleAttr(float(math.degrees(light.angle)))
                # UsdLux: focus is "an off-axis cosine power exponent", GL's spot exponent (spec 8.4)
                shaping.CreateShapingFocusAttr(float(light.exponent))
        usd.CreateColorAttr(Gf.Vec3f(*map(float, light.color)))
        usd.CreateIntensityAttr(1.0)
        if not light.enabled:
            UsdGeom.Imageable(usd.GetPrim()).CreateVisibilityAttr(UsdGeom.Tokens.invisible)
        if own:
            self.xform_ops(UsdGeom.Xformable(usd.GetPrim()), node)
        self.stats["lights"] += 1

    def camera(self, node: ExportNode, prim_path, own: bool = True) -> None:
        from pxr import UsdGeom

        cam = UsdGeom.Camera.Define(self.stage, prim_path)
        cam.CreateFocalLengthAttr(FOCAL_LENGTH)
        aperture = 2.0 * FOCAL_LENGTH * math.tan(CAMERA_FOV / 2)
        cam.CreateVerticalApertureAttr(float(aperture))
        cam.CreateHorizontalApertureAttr(float(aperture * 16.0 / 9.0))
        cam.CreateClippingRangeAttr((1.0, 1.0e7))
        if own:
            self.xform_ops(cam, node)
        self.stats["cameras"] += 1
