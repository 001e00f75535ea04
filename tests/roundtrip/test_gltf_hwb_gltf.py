"""glTF -> .hwb -> glTF keeps what HoloWeb can express (issue 4, section 4).

Names, hierarchy, triangle counts, materials, textures, lights and cameras
survive; positions within one quantum of the 16-bit position quantization;
the world transform of every node, sampled at 50 times over each animation
clip (one conversion per clip, `--animation i`) and evaluated by the glTF
specification's own rules (the independent evaluator in
tests/exporters/hw_gltf_eval.py, CUBICSPLINE included), matches the source
within 0.1 % of the scene's bounding-box diagonal and 0.5 degrees.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from exporters.hw_gltf_eval import Gltf, rotation_angle_degrees
from exporters.test_gltf import validator_dir
from hwtool.api import convert
from hwtool.diagnostics import Diagnostics
from hwtool.options import ConvertOptions

FIXTURES = Path(__file__).resolve().parent.parent.parent / "fixtures" / "gltf"
CASES = [
    "khronos/BoxAnimated/glTF/BoxAnimated.gltf",
    "khronos/AnimatedTriangle/glTF/AnimatedTriangle.gltf",
    "khronos/InterpolationTest/glTF-Binary/InterpolationTest.glb",
    "khronos/CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb",
    "khronos/BoxTextured/glTF/BoxTextured.gltf",
    "khronos/Cameras/glTF/Cameras.gltf",
    "khronos/SimpleMeshes/glTF/SimpleMeshes.gltf",
    "khronos/OrientationTest/glTF-Binary/OrientationTest.glb",
    "blender-io/02_node_hierarchy/02_node_hierarchy.gltf",
    "blender-io/02_shared_mesh/02_shared_mesh.gltf",
    "blender-io/03_animated_cube/03_animated_cube.gltf",
    "bevy/animated_camera_and_light/animated_camera_and_light.glb",
]
POSITION_BITS = 16


def _fixture(case: str) -> Path:
    path = FIXTURES / case
    if not path.exists():
        matches = sorted((FIXTURES / Path(case).parent).glob("*.gl*"))
        if not matches:
            pytest.skip(f"fixture {case} not present")
        path = matches[0]
    return path


def _round_trip(source: Path, tmp: Path, animation: int | None) -> Path:
    options = ConvertOptions(animation=None if animation is None else str(animation))
    hwb = tmp / f"{source.stem}.{animation}.hwb"
    out = tmp / f"{source.stem}.{animation}.glb"
    convert(source, hwb, options, Diagnostics(echo=False))
    convert(hwb, out, ConvertOptions(), Diagnostics(echo=False))
    return out


def _paths(g: Gltf) -> dict[int, str]:
    """Node index -> path of names from the scene root (index suffix for unnamed/duplicate names)."""
    out = {}
    stack = [(n, "") for n in reversed(g.scene_nodes())]
    seen: dict[str, int] = {}
    while stack:
        i, prefix = stack.pop()
        node = g.json["nodes"][i]
        path = f"{prefix}/{node.get('name', '')}"
        k = seen.get(path, 0)
        seen[path] = k + 1
        if k:
            path = f"{path}#{k}"
        out[i] = path
        for c in reversed(node.get("children", [])):
            stack.append((c, path))
    return out


def _triangles(g: Gltf, mesh: int) -> int:
    total = 0
    for prim in g.json["meshes"][mesh]["primitives"]:
        mode = prim.get("mode", 4)
        count = (g.json["accessors"][prim["indices"]]["count"] if "indices" in prim
                 else g.json["accessors"][prim["attributes"]["POSITION"]]["count"])
        total += {4: count // 3, 5: max(count - 2, 0), 6: max(count - 2, 0)}.get(mode, 0)
    return total


def _diagonal(g: Gltf) -> float:
    points = [p for _, _, p in g.mesh_world_positions(0.0)]
    points += [m[:3, 3][None] for m in g.world_matrices(0.0).values()]
    allp = np.concatenate(points)
    return float(np.linalg.norm(allp.max(0) - allp.min(0))) or 1.0


def _compare_static(src: Gltf, out: Gltf) -> None:
    sp, op = _paths(src), _paths(out)
    assert sorted(sp.values()) == sorted(op.values())           # names and hierarchy
    by_path = {v: k for k, v in op.items()}
    for i, path in sp.items():
        a, b = src.json["nodes"][i], out.json["nodes"][by_path[path]]
        assert ("mesh" in a) == ("mesh" in b), path
        if "mesh" in a:
            assert _triangles(src, a["mesh"]) == _triangles(out, b["mesh"]), path
        assert ("camera" in a) == ("camera" in b), path
        la = a.get("extensions", {}).get("KHR_lights_punctual")
        lb = b.get("extensions", {}).get("KHR_lights_punctual")
        assert (la is None) == (lb is None), path
        if la is not None:
            ta = src.json["extensions"]["KHR_lights_punctual"]["lights"][la["light"]]["type"]
            tb = out.json["extensions"]["KHR_lights_punctual"]["lights"][lb["light"]]["type"]
            assert ta == tb, path
    # meshes shared by several nodes stay shared
    def shared(g):
        uses: dict[int, int] = {}
        for n in g.json.get("nodes", []):
            if "mesh" in n:
                uses[n["mesh"]] = uses.get(n["mesh"], 0) + 1
        return sorted(v for v in uses.values() if v > 1)
    assert shared(src) == shared(out)
    names = lambda g, key: sorted(m.get("name", "") for m in g.json.get(key, []))  # noqa: E731
    used_src = {p.get("material") for m in src.json.get("meshes", []) for p in m["primitives"]} - {None}
    src_materials = sorted(src.json["materials"][i].get("name", "") for i in used_src)
    assert set(src_materials) <= set(names(out, "materials")) | {""}
    # every image the source's textures use arrives byte for byte (textures sharing one image
    # may become one)
    used = {t["source"] for t in src.json.get("textures", []) if "source" in t}
    src_images = {_image_bytes(src, src.json["images"][i]) for i in used}
    out_images = {_image_bytes(out, im) for im in out.json.get("images", [])}
    assert src_images == out_images


def _image_bytes(g: Gltf, image: dict) -> bytes:
    if "bufferView" in image:
        return g.view_bytes(image["bufferView"])
    return (g.base / image["uri"]).read_bytes()


def _compare_positions(src: Gltf, out: Gltf) -> None:
    from scipy.spatial import cKDTree

    sp, op = _paths(src), _paths(out)
    by_path = {v: k for k, v in op.items()}
    src_world, out_world = src.world_matrices(0.0, None), out.world_matrices(0.0, None)
    for i, path in sp.items():
        node = src.json["nodes"][i]
        if "mesh" not in node or "skin" in node:
            continue
        j = by_path[path]
        a = np.concatenate([src.accessor(p["attributes"]["POSITION"])
                            for p in src.json["meshes"][node["mesh"]]["primitives"]])
        b = np.concatenate([out.accessor(p["attributes"]["POSITION"])
                            for p in out.json["meshes"][out.json["nodes"][j]["mesh"]]["primitives"]])
        wa = a @ src_world[i][:3, :3].T + src_world[i][:3, 3]
        wb = b @ out_world[j][:3, :3].T + out_world[j][:3, 3]
        half = 0.5 * float(np.ptp(wa, axis=0).max())
        quantum = half * 2.0 ** (1 - POSITION_BITS) * 1.01 + 1e-6 * max(half, 1e-3)
        d_ab = cKDTree(wb).query(wa)[0].max()
        d_ba = cKDTree(wa).query(wb)[0].max()
        assert max(d_ab, d_ba) <= quantum, (path, max(d_ab, d_ba), quantum)


def _compare_motion(src: Gltf, out: Gltf, animation: int | None) -> tuple[float, float]:
    sp, op = _paths(src), _paths(out)
    by_path = {v: k for k, v in op.items()}
    diagonal = _diagonal(src)
    length = src.animation_length(animation) if animation is not None else 0.0
    times = np.linspace(0.0, length, 50) if length > 0 else [0.0]
    worst_pos, worst_rot = 0.0, 0.0
    out_anim = 0 if out.json.get("animations") else None
    for t in times:
        a_world = src.world_matrices(t, animation)
        b_world = out.world_matrices(t, out_anim)
        for i, path in sp.items():
            if i not in a_world:
                continue
            a, b = a_world[i], b_world[by_path[path]]
            worst_pos = max(worst_pos, float(np.linalg.norm(a[:3, 3] - b[:3, 3])))
            if abs(np.linalg.det(a[:3, :3])) > 1e-12 and abs(np.linalg.det(b[:3, :3])) > 1e-12:
                worst_rot = max(worst_rot, rotation_angle_degrees(a, b))
    return worst_pos / diagonal, worst_rot


def _check_validator(path: Path) -> None:
    """No validator errors (only when node and gltf-validator are installed)."""
    import json
    import shutil
    import subprocess

    base = validator_dir()
    if shutil.which("node") is None or base is None:
        return
    script = Path(__file__).resolve().parent.parent / "exporters" / "validate_gltf.mjs"
    run = subprocess.run(["node", str(script), str(path), str(base)], capture_output=True, text=True,
                         timeout=120, check=True)
    issues = json.loads(run.stdout)["issues"]
    assert issues["numErrors"] == 0, issues["messages"]


@pytest.mark.parametrize("case", CASES, ids=lambda c: Path(c).stem)
def test_round_trip(case, tmp_path):
    source = _fixture(case)
    src = Gltf(source)
    clips = range(len(src.json.get("animations", []))) or [None]
    for animation in clips:
        out_path = _round_trip(source, tmp_path, animation)
        out = Gltf(out_path)
        if animation in (None, 0):
            _check_validator(out_path)
            _compare_static(src, out)
            _compare_positions(src, out)
        pos, rot = _compare_motion(src, out, animation)
        assert pos <= 1e-3, f"clip {animation}: position off by {pos:.3%} of the diagonal"
        assert rot <= 0.5, f"clip {animation}: rotation off by {rot:.3f} degrees"


def test_evaluator_cubicspline_matches_a_hand_computed_point(tmp_path):
    """The independent evaluator's CUBICSPLINE: at the middle of [0, 1] with values 0 -> 1, zero tangents
    the Hermite curve gives 0.5; with out-tangent 2 at the first key, 0.5 + 2/8."""
    import json
    import struct

    times = np.array([0.0, 1.0], np.float32)
    values = np.array([[0, 0, 0], [0, 0, 0], [2, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0]], np.float32)
    blob = times.tobytes() + values.tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "n"}],
           "buffers": [{"byteLength": len(blob)}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 8},
                           {"buffer": 0, "byteOffset": 8, "byteLength": len(blob) - 8}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR"},
                         {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3"}],
           "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}],
                           "samplers": [{"input": 0, "output": 1, "interpolation": "CUBICSPLINE"}]}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    glb = (struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(text) + 8 + len(blob))
           + struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(blob), 0x004E4942) + blob)
    path = tmp_path / "cubic.glb"
    path.write_bytes(glb)
    x = Gltf(path).world_matrices(0.5)[0][0, 3]
    assert x == pytest.approx(0.5 + 2 * (0.125 - 0.5 + 0.5) * 1.0 * 0 + 2 * 0.125)
    assert math.isclose(Gltf(path).world_matrices(1.0)[0][0, 3], 1.0)


def test_msft_lod_round_trip(tmp_path):
    """hwtool --lod -> glTF with MSFT_lod -> .hwb -> glTF: the same LOD nodes, names and triangle counts."""
    source = _fixture("khronos/Duck/glTF-Binary/Duck.glb")
    first, hwb, again = tmp_path / "lod.glb", tmp_path / "lod.hwb", tmp_path / "again.glb"
    diag = Diagnostics(echo=False)
    convert(source, tmp_path / "chain.hwb", ConvertOptions(lod=(1.0, 0.2)), diag)
    convert(tmp_path / "chain.hwb", first, ConvertOptions(), diag)
    convert(first, hwb, ConvertOptions(), diag)
    convert(hwb, again, ConvertOptions(), diag)
    a, b = Gltf(first), Gltf(again)

    def lods(g):
        out = []
        for n in g.json["nodes"]:
            ids = n.get("extensions", {}).get("MSFT_lod", {}).get("ids")
            if ids:
                levels = [n] + [g.json["nodes"][i] for i in ids]
                out.append([(lv.get("name"), _triangles(g, lv["mesh"])) for lv in levels])
        return out

    assert lods(a) and lods(a) == lods(b)
    assert lods(a)[0][0][1] > lods(a)[0][1][1]
    _compare_static(a, b)
    _check_validator(again)


def _texcoords_by_vertex(g: Gltf) -> tuple[np.ndarray, np.ndarray]:
    """Every textured vertex as (world position / diagonal, normal) and its TEXCOORD_0."""
    keys, uvs = [], []
    world = g.world_matrices(0.0, None)
    diagonal = _diagonal(g)
    for i, node in enumerate(g.json["nodes"]):
        for p in g.json["meshes"][node["mesh"]]["primitives"] if "mesh" in node else []:
            attributes = p["attributes"]
            if "TEXCOORD_0" not in attributes:
                continue
            pos = g.accessor(attributes["POSITION"]) @ world[i][:3, :3].T + world[i][:3, 3]
            normal = g.accessor(attributes["NORMAL"]) @ world[i][:3, :3].T
            normal /= np.linalg.norm(normal, axis=1, keepdims=True)
            keys.append(np.hstack([pos / diagonal, normal]))
            uvs.append(g.accessor(attributes["TEXCOORD_0"]))
    return np.concatenate(keys), np.concatenate(uvs)


def test_texture_coordinates_beyond_the_stream_range_survive(tmp_path):
    """BoxTextured's UVs run 0..6: glTF -> .hwb -> glTF gives the same UVs, not shifted or
    clamped, within the stream's 12 bits per repeat (the Texture's scale restores them)."""
    from scipy.spatial import cKDTree

    source = _fixture("khronos/BoxTextured/glTF/BoxTextured.gltf")
    hwb, out, diag = tmp_path / "box.hwb", tmp_path / "box.glb", Diagnostics(echo=False)
    convert(source, hwb, ConvertOptions(), diag)
    assert "HW-W-TEXCOORD-RANGE" not in {i.code for i in diag.warnings}
    convert(hwb, out, ConvertOptions(), Diagnostics(echo=False))
    src_keys, src_uv = _texcoords_by_vertex(Gltf(source))
    out_keys, out_uv = _texcoords_by_vertex(Gltf(out))
    assert np.ptp(src_uv, axis=0).max() > 2.0  # the case: more than the stream's [-1, 1) holds
    distance, nearest = cKDTree(out_keys).query(src_keys)
    assert distance.max() < 1e-2
    np.testing.assert_allclose(out_uv[nearest], src_uv, atol=2.0 ** -12)
