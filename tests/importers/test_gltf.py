"""glTF importer: every fixture converts, what the asset holds arrives, malformed input fails in one line."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics, Severity
from hwtool.errors import FormatError, UnsupportedError
from hwtool.importers import gltf
from hwtool.model import children_of
from hwtool.model.validate import validate
from hwtool.model.walk import iter_nodes
from hwtool.options import ConvertOptions

from .gltf_helpers import glb

ROOT = Path(__file__).resolve().parents[2]
GLTF = ROOT / "fixtures" / "gltf"
SHARED_GLTF = ROOT.parent / "shared" / "fixtures" / "gltf"
FIXTURES = sorted(p for p in GLTF.rglob("*") if p.suffix in (".gltf", ".glb"))

# rendered triangles per fixture, from shared/fixtures/CATALOG.md (trimesh's count)
CATALOG_TRIANGLES = {
    "khronos/Box/glTF-Binary/Box.glb": 12, "khronos/BoxTextured/glTF/BoxTextured.gltf": 12,
    "khronos/CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb": 3624, "khronos/Duck/glTF-Binary/Duck.glb": 4212,
    "khronos/OrientationTest/glTF-Binary/OrientationTest.glb": 524,
    "khronos/SimpleMeshes/glTF/SimpleMeshes.gltf": 2,
    "khronos/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf": 12,
    "khronos/TextureTransformTest/glTF/TextureTransformTest.gltf": 24,
    "khronos/Triangle/glTF-Embedded/Triangle.gltf": 1,
    "khronos/TriangleWithoutIndices/glTF/TriangleWithoutIndices.gltf": 1,
    "blender-io/02_shared_mesh/02_shared_mesh.gltf": 24, "blender-io/02_node_hierarchy/02_node_hierarchy.gltf": 60,
    "asset-generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_04.gltf": 2,
    "asset-generator/Node_NegativeScale/Node_NegativeScale_03.gltf": 54,
}


def read(path, **options):
    diag = Diagnostics(echo=False)
    return gltf.read(Path(path), ConvertOptions(**options), diag), diag


def rendered_triangles(scene) -> int:
    """Triangles drawn: Geoms in the content, a Prototype's once per Instance."""
    per_proto = {}
    for n in iter_nodes(scene.roots):
        if n.KIND == "Prototype":
            per_proto[id(n)] = sum(len(g.geometry.decode().triangles) for g in iter_nodes([n]) if g.KIND == "Geom")
    total = 0
    stack = list(scene.roots)
    while stack:
        n = stack.pop()
        if n.KIND == "Prototype":
            continue
        if n.KIND == "Instance":
            total += per_proto[id(n.prototype)]
        if n.KIND == "Geom":
            total += len(n.geometry.decode().triangles)
        stack.extend(children_of(n))
    return total


@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: str(p.relative_to(GLTF)))
def test_every_fixture_converts_and_validates(path):
    from hwtool.binary.reader import from_bytes
    from hwtool.binary.writer import to_bytes
    scene, diag = read(path)
    errors = [i for i in validate(scene) if i.severity is Severity.ERROR]
    assert not errors, errors[:3]
    data = to_bytes(scene)
    assert to_bytes(from_bytes(data)) == data
    rel = str(path.relative_to(GLTF))
    if rel in CATALOG_TRIANGLES:
        assert rendered_triangles(scene) == CATALOG_TRIANGLES[rel]


@pytest.mark.skipif(not (SHARED_GLTF / "blender-io" / "24_animation_pointer").exists(),
                    reason="shared fixtures not present")
def test_live_sweep_of_the_large_shared_fixture():
    scene, diag = read(SHARED_GLTF / "blender-io/24_animation_pointer/24_animation_pointer.gltf")
    assert not [i for i in validate(scene) if i.severity is Severity.ERROR]
    kinds = [n.KIND for n in iter_nodes(scene.roots)]
    assert kinds.count("Light") == 4 and kinds.count("TeleportTarget") == 4
    assert {"HW-W-GLTF-CHANNEL-DROPPED"} <= {i.code for i in diag.warnings}


def test_names_hierarchy_materials_textures_survive():
    path = GLTF / "khronos/CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb"
    doc = _json(path)
    scene, _ = read(path)
    groups = {n.name: n for n in iter_nodes(scene.roots) if n.KIND == "Group"}
    for node in doc["nodes"]:
        assert node["name"] in groups
        for c in node.get("children", []):
            assert any(k.name == doc["nodes"][c]["name"] for k in groups[node["name"]].children)
    materials = [n for n in scene.roots[0].children if n.KIND == "Material"]
    assert [m.name for m in materials] == [m["name"] for m in doc["materials"]]
    texture = next(n for n in scene.roots[0].children if n.KIND == "Texture")
    assert texture.image[:3] == b"\xff\xd8\xff"  # the original JPEG bytes
    assert sum(1 for n in iter_nodes(scene.roots) if n.KIND == "Instance") == 2


def test_lights_and_cameras():
    scene, _ = read(GLTF / "bevy/animated_camera_and_light/animated_camera_and_light.glb")
    kinds = [n.KIND for n in iter_nodes(scene.roots)]
    assert kinds.count("Light") == 3 and kinds.count("AvatarSoul") == 1 and kinds.count("TeleportTarget") == 1
    env = scene.roots[0].children[-1]
    assert env.name == "environment" and env.children[0].KIND == "EnvironmentProximitySphere"
    scene, _ = read(GLTF / "khronos/Cameras/glTF/Cameras.gltf")
    assert [n.KIND for n in iter_nodes(scene.roots)].count("TeleportTarget") == 2


def test_units_are_centimetres():
    scene, _ = read(GLTF / "khronos/Box/glTF-Binary/Box.glb")
    geom = next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom")
    extent = np.ptp(geom.transform.apply_points(geom.geometry.decode().positions), axis=0)
    assert sorted(extent) == pytest.approx([100, 100, 100], rel=1e-3)  # a 1 m box


def test_primitive_modes_become_points_lines_triangles():
    counts = {}
    for i, expect in [(0, "points"), (1, "lines"), (2, "lines"), (3, "lines"), (5, "triangles")]:
        scene, _ = read(GLTF / f"asset-generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_{i:02d}.gltf")
        d = next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom").geometry.decode()
        counts[i] = {"points": len(d.points), "lines": len(d.lines), "triangles": len(d.triangles)}
        assert counts[i][expect] > 0
    n = {}
    for i in (2, 3):
        doc = _json(GLTF / f"asset-generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_{i:02d}.gltf")
        n[i] = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]["count"]
    assert counts[2]["lines"] == n[2] and counts[3]["lines"] == n[3] - 1  # a loop closes, a strip does not


# --- built assets ---------------------------------------------------------------------------

def _tri_doc(positions: np.ndarray, extra_attr=None, **prim):
    blob = positions.astype("<f4").tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"name": "n", "mesh": 0}],
           "meshes": [{"name": "m", "primitives": [{"attributes": {"POSITION": 0}, **prim}]}],
           "buffers": [{"byteLength": len(blob)}],
           "bufferViews": [{"buffer": 0, "byteLength": len(blob)}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": len(positions), "type": "VEC3",
                          "min": positions.min(0).tolist(), "max": positions.max(0).tolist()}]}
    return doc, blob


def _write(tmp_path, doc, blob=b"", name="t.glb") -> Path:
    path = tmp_path / name
    path.write_bytes(glb(doc, blob))
    return path


TRI = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)


def test_quantized_normalized_positions(tmp_path):
    q = np.array([[0, 0, 0], [32767, 0, 0], [0, 32767, 0]], dtype="<i2")
    blob = q.tobytes() + b"\0\0"
    doc, _ = _tri_doc(TRI)
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    doc["accessors"][0].update(componentType=5122, normalized=True)
    doc["buffers"][0]["byteLength"] = len(blob)
    doc["bufferViews"][0].update(byteLength=len(blob))
    scene, _ = read(_write(tmp_path, doc, blob))
    geom = next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom")
    pts = geom.transform.apply_points(geom.geometry.decode().positions)
    assert np.ptp(pts, axis=0)[:2] == pytest.approx([100, 100], rel=1e-3)


def test_data_uri_and_sparse(tmp_path):
    base = TRI.astype("<f4").tobytes()
    sparse_idx, sparse_val = np.array([2], "<u2").tobytes() + b"\0\0", np.array([[0, 5, 0]], "<f4").tobytes()
    blob = base + sparse_idx + sparse_val
    doc, _ = _tri_doc(TRI)
    doc["buffers"] = [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                       + base64.b64encode(blob).decode()}]
    doc["bufferViews"] = [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 2},
                          {"buffer": 0, "byteOffset": 40, "byteLength": 12}]
    doc["accessors"][0]["sparse"] = {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                                     "values": {"bufferView": 2}}
    path = tmp_path / "t.gltf"
    path.write_text(json.dumps(doc))
    scene, _ = read(path)
    geom = next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom")
    pts = geom.transform.apply_points(geom.geometry.decode().positions)
    assert pts[:, 1].max() == pytest.approx(500, rel=1e-3)


def test_draco_primitive(tmp_path):
    import DracoPy
    import trimesh
    sphere = trimesh.creation.icosphere(2)
    data = DracoPy.encode(sphere.vertices.astype("f4"), sphere.faces.astype("u4"))
    blob = bytes(data) + b"\0" * (-len(data) % 4)
    doc = {"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"],
           "extensionsRequired": ["KHR_draco_mesh_compression"], "nodes": [{"mesh": 0}],
           "scenes": [{"nodes": [0]}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "extensions": {
               "KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0}}}}]}],
           "accessors": [{"componentType": 5126, "count": len(sphere.vertices), "type": "VEC3",
                          "min": [-1, -1, -1], "max": [1, 1, 1]},
                         {"componentType": 5125, "count": sphere.faces.size, "type": "SCALAR"}],
           "bufferViews": [{"buffer": 0, "byteLength": len(data)}], "buffers": [{"byteLength": len(blob)}]}
    scene, diag = read(_write(tmp_path, doc, blob))
    assert rendered_triangles(scene) == len(sphere.faces)
    assert [i.code for i in diag.warnings] == ["HW-W-REQUANTIZE"]   # a lossy source coded again, said once


def test_gpu_instancing_and_msft_lod(tmp_path):
    doc, blob = _tri_doc(TRI)
    offsets = np.array([[0, 0, 0], [5, 0, 0], [10, 0, 0]], "<f4").tobytes()
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(offsets)})
    doc["accessors"].append({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"})
    blob += offsets
    doc["buffers"][0]["byteLength"] = len(blob)
    doc["extensionsUsed"] = ["EXT_mesh_gpu_instancing", "MSFT_lod"]
    doc["nodes"][0]["extensions"] = {"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 1}}}
    scene, _ = read(_write(tmp_path, doc, blob))
    assert [n.KIND for n in iter_nodes(scene.roots)].count("Instance") == 3
    doc["nodes"][0] = {"name": "fine", "mesh": 0, "extensions": {"MSFT_lod": {"ids": [1]}},
                       "extras": {"MSFT_screencoverage": [0.5, 0.1]}}
    doc["nodes"].append({"name": "coarse", "mesh": 0})
    scene, _ = read(_write(tmp_path, doc, blob))
    lod = next(n for n in iter_nodes(scene.roots) if n.KIND == "LOD")
    holder = next(n for n in iter_nodes(scene.roots) if children_of(n) and children_of(n)[0] is lod)
    assert [c.name for c in holder.children[1:]] == ["coarse", "fine"]


def test_animation_pointer_color_becomes_colorer(tmp_path):
    doc, blob = _tri_doc(TRI, material=0)
    times, colors = np.array([0, 1], "<f4").tobytes(), np.array([[1, 0, 0, 1], [0, 1, 0, 1]], "<f4").tobytes()
    doc["bufferViews"] += [{"buffer": 0, "byteOffset": len(blob), "byteLength": 8},
                           {"buffer": 0, "byteOffset": len(blob) + 8, "byteLength": 32}]
    doc["accessors"] += [{"bufferView": 1, "componentType": 5126, "count": 2, "type": "SCALAR",
                          "min": [0], "max": [1]},
                         {"bufferView": 2, "componentType": 5126, "count": 2, "type": "VEC4"}]
    blob += times + colors
    doc["buffers"][0]["byteLength"] = len(blob)
    doc["materials"] = [{"name": "paint"}]
    doc["extensionsUsed"] = ["KHR_animation_pointer"]
    doc["animations"] = [{"samplers": [{"input": 1, "output": 2}], "channels": [{"sampler": 0, "target": {
        "path": "pointer", "extensions": {"KHR_animation_pointer": {
            "pointer": "/materials/0/pbrMetallicRoughness/baseColorFactor"}}}}]}]
    scene, _ = read(_write(tmp_path, doc, blob))
    colorer = next(n for n in iter_nodes(scene.roots) if n.KIND == "Colorer")
    assert colorer.points[0][1:] == (1.0, 0.0, 0.0) and colorer.points[-1][1:] == (0.0, 1.0, 0.0)
    assert colorer.forward_time == 1.0


def test_animation_choice_and_skin_baking():
    path = GLTF / "khronos/Fox/glTF-Binary/Fox.glb"
    names = [a["name"] for a in _json(path)["animations"]]
    scene, diag = read(path, animation="Run", bake_fps=10)
    listed = next(i for i in diag.warnings if i.code == "HW-W-GLTF-ANIMATIONS")
    assert "Run" not in listed.message.split("not imported:")[1] and names[0] in listed.message
    tloop = next(n for n in iter_nodes(scene.roots) if n.KIND == "TLoop")
    holder = next(n for n in iter_nodes(scene.roots) if children_of(n) and children_of(n)[0] is tloop)
    length = tloop.forward_time
    assert len(holder.children) - 1 == round(length * 10) + 1
    scene, diag = read(path, bake=False)
    assert "HW-W-GLTF-NOT-BAKED" in {i.code for i in diag.warnings}
    from hwtool.errors import UsageError
    with pytest.raises(UsageError):
        read(path, animation="Dance")
    assert not any(n.KIND == "TLoop" for n in iter_nodes(scene.roots))


def test_morph_animation_is_baked_in_place():
    scene, _ = read(GLTF / "khronos/AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb", bake_fps=5)
    tloop = next(n for n in iter_nodes(scene.roots) if n.KIND == "TLoop")
    holder = next(n for n in iter_nodes(scene.roots) if children_of(n) and children_of(n)[0] is tloop)
    frames = [next(g for g in iter_nodes([f]) if g.KIND == "Geom") for f in holder.children[1:]]
    first = frames[0].transform.apply_points(frames[0].geometry.decode().positions)
    middle = frames[len(frames) // 2].transform.apply_points(frames[len(frames) // 2].geometry.decode().positions)
    assert np.abs(np.sort(first, 0) - np.sort(middle, 0)).max() > 1.0  # the cube deforms (cm)


def test_baked_frames_share_one_generalized_mesh(monkeypatch):
    """Every frame of a baked animation is ordered by the first frame's positions, so the
    mesh builder runs once per primitive, not once per frame (compress.walk_cache)."""
    from hwtool.compress import encoder, walk_cache
    encoder.forget_walks()
    builds = []
    real = walk_cache.build_mesh
    monkeypatch.setattr(walk_cache, "build_mesh", lambda *a, **k: builds.append(1) or real(*a, **k))
    scene, _ = read(GLTF / "khronos/RiggedSimple/glTF-Binary/RiggedSimple.glb", bake_fps=10)
    geoms = [g for g in iter_nodes(scene.roots) if g.KIND == "Geom"]
    assert len(geoms) > 10 and len(builds) == 1


def _json(path: Path) -> dict:
    data = path.read_bytes()
    if data[:4] == b"glTF":
        length = struct.unpack_from("<I", data, 12)[0]
        return json.loads(data[20:20 + length])
    return json.loads(data)


# --- malformed and hostile input ----------------------------------------------------------

def _box_glb() -> bytes:
    return (GLTF / "khronos/Box/glTF-Binary/Box.glb").read_bytes()


@pytest.mark.parametrize("mutate, code", [
    (lambda b: b[:10], "HW-E-GLB-HEADER"),
    (lambda b: b[:4] + struct.pack("<I", 1) + b[8:], "HW-E-GLB-VERSION"),
    (lambda b: b[:len(b) - 40], "HW-E-GLB-LENGTH"),
    (lambda b: b[:12] + struct.pack("<I", 10 ** 6) + b[16:], "HW-E-GLB-CHUNK"),
    (lambda b: b[:20] + b"}" + b[21:], "HW-E-GLTF-JSON"),
])
def test_malformed_glb_is_one_format_error(tmp_path, mutate, code):
    path = tmp_path / "bad.glb"
    path.write_bytes(mutate(_box_glb()))
    with pytest.raises(FormatError) as info:
        read(path)
    assert info.value.code == code
    assert "\n" not in info.value.one_line()


@pytest.mark.parametrize("edit, code", [
    (lambda d: d["accessors"][0].update(count=10 ** 6), "HW-E-GLTF-ACCESSOR-LENGTH"),
    (lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(POSITION=99), "HW-E-GLTF-REFERENCE"),
    (lambda d: d["bufferViews"][0].update(byteLength=10 ** 6), "HW-E-GLTF-BUFFERVIEW"),
    (lambda d: d["nodes"].append({"children": [0]}) or d["nodes"][0].update(children=[1]), "HW-E-GLTF-GRAPH"),
    (lambda d: d["accessors"][0].update(componentType=1), "HW-E-GLTF-ACCESSOR"),
    (lambda d: d["asset"].update(version="1.0"), "HW-E-GLTF-VERSION"),
    (lambda d: d.update(nodes={"a": 1}), "HW-E-GLTF-SCHEMA"),
    (lambda d: d["accessors"][0].update(count=10 ** 12, bufferView=None), "HW-E-LIMIT-VERTICES"),
    (lambda d: d["nodes"][0].update(mesh="0"), "HW-E-GLTF-SCHEMA"),
])
def test_malformed_json_is_one_format_error(tmp_path, edit, code):
    from hwtool.errors import HwError
    doc, blob = _tri_doc(TRI)
    edit(doc)
    with pytest.raises(HwError) as info:
        read(_write(tmp_path, doc, blob))
    assert info.value.code == code


def test_index_out_of_range(tmp_path):
    doc, blob = _tri_doc(TRI, indices=1)
    idx = np.array([0, 1, 7], "<u2").tobytes() + b"\0\0"
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": 6})
    doc["accessors"].append({"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"})
    blob += idx
    doc["buffers"][0]["byteLength"] = len(blob)
    with pytest.raises(FormatError, match="past the 3 vertices"):
        read(_write(tmp_path, doc, blob))


def test_required_unknown_extension_is_unsupported(tmp_path):
    doc, blob = _tri_doc(TRI)
    doc["extensionsRequired"] = doc["extensionsUsed"] = ["KHR_future_thing"]
    with pytest.raises(UnsupportedError):
        read(_write(tmp_path, doc, blob))


def test_external_references_stay_inside_the_folder(tmp_path):
    outside = tmp_path / "outside.bin"
    outside.write_bytes(TRI.astype("<f4").tobytes())
    inner = tmp_path / "asset"
    inner.mkdir()
    doc, _ = _tri_doc(TRI)
    doc["buffers"][0]["uri"] = "../outside.bin"
    path = inner / "t.gltf"
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatError) as info:
        read(path)
    assert info.value.code == "HW-E-GLTF-URI-EXTERNAL"
    scene, _ = read(path, allow_external=True)
    assert rendered_triangles(scene) == 1
    doc["buffers"][0]["uri"] = "missing.bin"
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="does not exist"):
        read(path)


def test_cli_exit_code_and_one_line(tmp_path):
    from click.testing import CliRunner

    from hwtool.cli import main
    bad = tmp_path / "bad.glb"
    bad.write_bytes(_box_glb()[:30])
    result = CliRunner().invoke(main, ["convert", str(bad), "-o", str(tmp_path / "out.hwb")])
    assert result.exit_code == 1
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "[HW-E-GLB" in lines[0]
    assert not (tmp_path / "out.hwb").exists()


@pytest.mark.parametrize("source", ["khronos/BoxAnimated/glTF/BoxAnimated.gltf",
                                    "khronos/SimpleSkin/glTF/SimpleSkin.gltf",
                                    "khronos/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf"])
def test_mutated_json_reads_or_fails_as_hwerror(tmp_path, source):
    """Seeded mutations of JSON values (wrong types, out-of-range numbers): never another exception."""
    import copy
    import random
    import shutil

    from hwtool.errors import HwError
    src = GLTF / source
    for f in src.parent.iterdir():
        if f.suffix != ".gltf":
            shutil.copy(f, tmp_path / f.name)
    doc = json.loads(src.read_text())

    def paths(o, p=()):
        yield p
        items = o.items() if isinstance(o, dict) else enumerate(o) if isinstance(o, list) else ()
        for k, v in items:
            yield from paths(v, p + (k,))

    candidates = [p for p in paths(doc) if p]
    values = [None, -1, 0, 10 ** 9, "x", [], {}, 1.5, True, [-1], {"a": 1}, 2 ** 40]
    rng = random.Random(source)
    for _ in range(40):
        mutated = copy.deepcopy(doc)
        path = rng.choice(candidates)
        target = mutated
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = rng.choice(values)
        (tmp_path / "t.gltf").write_text(json.dumps(mutated))
        try:
            read(tmp_path / "t.gltf", bake_fps=5)
        except HwError as exc:
            assert "\n" not in exc.one_line()


def test_texture_transform_and_v_flip(tmp_path):
    import io

    from PIL import Image
    png = io.BytesIO()
    Image.new("RGB", (2, 2), (255, 0, 0)).save(png, format="PNG")
    png = png.getvalue()
    doc, blob = _tri_doc(TRI, material=0)
    uv = np.array([[0, 0], [0.5, 0], [0, 0.25]], "<f4").tobytes()
    doc["bufferViews"] += [{"buffer": 0, "byteOffset": len(blob), "byteLength": len(uv)},
                           {"buffer": 0, "byteOffset": len(blob) + len(uv), "byteLength": len(png)}]
    doc["accessors"].append({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"})
    doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 1
    blob += uv + png
    doc["buffers"][0]["byteLength"] = len(blob)
    doc["images"] = [{"bufferView": 2, "mimeType": "image/png"}]
    doc["textures"] = [{"source": 0}]
    doc["extensionsUsed"] = ["KHR_texture_transform"]
    doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "extensions": {
        "KHR_texture_transform": {"offset": [0.25, 0.0], "scale": [2.0, 2.0]}}}}}]
    scene, _ = read(_write(tmp_path, doc, blob))
    texture = next(n for n in scene.roots[0].children if n.KIND == "Texture")
    assert texture.image == png
    geom = next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom")
    assert geom.texture_index == texture.index
    got = geom.geometry.decode().texcoords * (texture.scale_s, texture.scale_t)  # what is sampled
    want = np.array([[0.25, 1.0], [1.25, 1.0], [0.25, 0.5]])  # u' = 2u + 0.25, v' = 1 - 2v
    np.testing.assert_allclose(got, want, atol=2.0 ** -12)  # kept, not shifted


def test_every_truncation_of_a_glb_fails_cleanly(tmp_path):
    """Each prefix, with the header length patched to match, is rejected as an HwError or read."""
    from hwtool.errors import HwError
    data = _box_glb()
    path = tmp_path / "cut.glb"
    outcomes = set()
    json_end = 20 + struct.unpack_from("<I", data, 12)[0]
    for cut in range(12, len(data), 5):
        head = data[:8] + struct.pack("<I", cut) + data[12:cut]
        if 20 < cut < json_end:  # also shorten the JSON chunk to what is left of it
            head = head[:12] + struct.pack("<I", cut - 20) + head[16:]
        path.write_bytes(head)
        try:
            read(path)
            outcomes.add("read")
        except HwError as exc:
            assert "\n" not in exc.one_line()
            outcomes.add(exc.code)
    assert {"HW-E-GLB-CHUNK", "HW-E-GLTF-JSON"} <= outcomes


def _glb_parts(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    n = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20:20 + n]), data[28 + n:]


def test_mesh_weights_pointer_is_baked_once_for_the_nodes_without_own_weights(tmp_path):
    """KHR_animation_pointer `/meshes/0/weights` animates every node drawing mesh 0 that has no
    weights of its own (glTF 2.0 3.7.2.2): those nodes share one set of baked frames (one
    Prototype, an Instance each); a node with its own weights keeps them, unanimated."""
    doc, blob = _glb_parts(GLTF / "khronos/AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb")
    doc["nodes"] += [{"mesh": 0, "translation": [3, 0, 0], "name": "second"},
                     {"mesh": 0, "translation": [-3, 0, 0], "weights": [1.0, 0.0], "name": "own"}]
    doc["scenes"][0]["nodes"] = [0, 1, 2]
    doc["extensionsUsed"] = ["KHR_animation_pointer"]
    doc["animations"][0]["channels"][0]["target"] = {"path": "pointer", "extensions": {
        "KHR_animation_pointer": {"pointer": "/meshes/0/weights"}}}
    path = tmp_path / "pointer.glb"
    path.write_bytes(glb(doc, blob))
    scene, diag = read(path, bake_fps=5)
    assert "HW-W-GLTF-CHANNEL-DROPPED" not in {i.code for i in diag.warnings}
    tloops = [n for n in iter_nodes(scene.roots) if n.KIND == "TLoop"]
    assert len(tloops) == 1
    proto = next(n for n in iter_nodes(scene.roots) if n.KIND == "Prototype"
                 and any(t is tloops[0] for t in iter_nodes([n])))
    users = [n for n in iter_nodes(scene.roots) if n.KIND == "Instance" and n.prototype is proto]
    assert len(users) == 2
    holder = proto.children[0]
    frames = [next(g for g in iter_nodes([f]) if g.KIND == "Geom") for f in holder.children[1:]]
    assert len(frames) == round(tloops[0].forward_time * 5) + 1
    first, middle = (g.transform.apply_points(g.geometry.decode().positions) for g in (frames[0], frames[len(frames) // 2]))
    assert np.abs(np.sort(first, 0) - np.sort(middle, 0)).max() > 1.0  # the shared frames deform
    own = next(n for n in iter_nodes(scene.roots) if n.KIND == "Group" and n.name == "own")
    still = [g for g in iter_nodes([own]) if g.KIND == "Geom"]
    assert len(still) == 1 and not any(n.KIND in ("TLoop", "Instance") for n in iter_nodes([own]))
    assert validate(scene) == []


@pytest.mark.parametrize("where, count", [("mesh", 3), ("node", 1)])
def test_a_weight_count_unlike_the_target_count_is_warned(tmp_path, where, count):
    """glTF 2.0 3.7.2.2: weights MUST have one value per morph target.  Another count still
    converts (a missing weight poses as 0, an extra one is ignored), with a warning."""
    doc, blob = _glb_parts(GLTF / "khronos/AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb")
    doc["meshes" if where == "mesh" else "nodes"][0]["weights"] = [0.5] * count
    path = tmp_path / "weights.glb"
    path.write_bytes(glb(doc, blob))
    scene, diag = read(path, bake_fps=5)
    issue = next(i for i in diag.warnings if i.code == "HW-W-GLTF-WEIGHTS-COUNT")
    assert f"have {count} values for 2 morph targets" in issue.message and issue.where == "/nodes/0"
    assert validate(scene) == []


def test_animated_weights_not_whole_per_key_are_refused(tmp_path):
    """An output accessor whose values do not split evenly over the keys is an error at the channel."""
    from hwtool.errors import HwError
    doc, blob = _glb_parts(GLTF / "khronos/AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb")
    doc["accessors"][doc["animations"][0]["samplers"][0]["output"]]["count"] -= 1
    path = tmp_path / "ragged.glb"
    path.write_bytes(glb(doc, blob))
    with pytest.raises(HwError) as caught:
        read(path)
    assert caught.value.code == "HW-E-GLTF-ANIMATION" and "/animations/0/channels/0" in caught.value.one_line()
