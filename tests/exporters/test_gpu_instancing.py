"""EXT_mesh_gpu_instancing export: still anonymous Instances of one Prototype become one instanced node."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.api import convert
from hwtool.binary.writer import to_bytes
from hwtool.diagnostics import Diagnostics
from hwtool.exporters import gltf
from hwtool.options import ConvertOptions

from . import reference, scenes
from .hw_gltf_eval import Gltf
from .test_gltf import validate

EXT = "EXT_mesh_gpu_instancing"


@pytest.fixture(scope="module")
def forest_glb(tmp_path_factory):
    path = tmp_path_factory.mktemp("inst") / "forest.glb"
    stats = gltf.write(scenes.forest(), path, None, Diagnostics(echo=False))
    return path, stats


def _instanced(doc) -> dict[str, int]:
    """node name -> instance count of every node with the extension."""
    out = {}
    for node in doc["nodes"]:
        ext = node.get("extensions", {}).get(EXT)
        if ext is not None:
            count = {doc["accessors"][a]["count"] for a in ext["attributes"].values()}
            assert len(count) == 1
            out[node["name"]] = count.pop()
    return out


def test_which_uses_are_folded(forest_glb):
    path, stats = forest_glb
    doc = Gltf(path).json
    assert doc["extensionsUsed"] == [EXT] and doc["extensionsRequired"] == [EXT]
    # the animated grove draws its 6 trees itself; the park, which has its own mesh, gets a child
    assert _instanced(doc) == {"grove": 6, "tree": 3}
    assert stats["gpu_instances"] == 9 and stats["instanced_nodes"] == 2
    by_name = {}
    for i, node in enumerate(doc["nodes"]):
        by_name.setdefault(node.get("name"), []).append(i)
    park = doc["nodes"][by_name["park"][0]]
    assert [doc["nodes"][c]["name"] for c in park["children"]] == ["tree"]
    # named instances, a single use and an animated one keep nodes that share the mesh
    mesh = doc["nodes"][by_name["grove"][0]]["mesh"]
    for name in ("oak_a", "oak_b"):
        assert doc["nodes"][by_name[name][0]]["mesh"] == mesh
    assert len(doc["meshes"]) == 2   # the tree and the fountain, each written once
    swaying = doc["nodes"][by_name["swaying"][0]]
    assert len(swaying["children"]) == 2 and EXT not in swaying.get("extensions", {})


def test_world_positions_match_the_model(forest_glb):
    path, stats = forest_glb
    g = Gltf(path)
    scene = scenes.forest()
    for t in np.linspace(0.0, stats["animation_seconds"], 8)[:-1] + 0.05:   # off the loops' wrap points
        ref = reference.drawn_geoms(scene, t)
        drawn: dict[str, list] = {}
        for node, k, positions in g.mesh_world_positions(t):
            name = g.json["meshes"][g.json["nodes"][node]["mesh"]]["primitives"][k]["extras"]["name"]
            drawn.setdefault(name, []).append(positions * 100.0)
        assert {k: len(v) for k, v in drawn.items()} == {k: len(v) for k, v in ref.items()}
        for name, uses in drawn.items():
            for positions in uses:
                assert min(np.abs(c - positions).max() for c in ref[name]) < 1e-3, (name, t)


def test_validator_reports_no_errors(forest_glb):
    report = validate(forest_glb[0])
    assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]
    assert report["issues"]["numWarnings"] == 0, report["issues"]["messages"]


def test_round_trip_gives_instancing_back(forest_glb, tmp_path):
    """glTF (instanced) -> .hwb -> glTF: the same instanced nodes, the same world positions."""
    first, _ = forest_glb
    hwb, second = tmp_path / "forest.hwb", tmp_path / "again.glb"
    convert(first, hwb, ConvertOptions(), Diagnostics(echo=False))
    convert(hwb, second, ConvertOptions(), Diagnostics(echo=False))
    a, b = Gltf(first), Gltf(second)
    assert _instanced(b.json) == _instanced(a.json)
    assert validate(second)["issues"]["numErrors"] == 0
    for t in (0.0, 0.7):
        pa, pb = _trunk_positions(a, t), _trunk_positions(b, t)
        diagonal = float(np.linalg.norm(pa.max(0) - pa.min(0)))
        assert np.abs(pa - pb).max() < 1e-3 * diagonal


def _trunk_positions(g: Gltf, t: float) -> np.ndarray:
    """Every drawn corner of every tree at time t, sorted (the trees' order may differ)."""
    drawn = [p for node, k, p in g.mesh_world_positions(t)
             if g.json["meshes"][g.json["nodes"][node]["mesh"]].get("name") == "tree"]
    return np.sort(np.concatenate(drawn), axis=0)


def test_non_instanced_scene_has_no_extension(tmp_path):
    path = tmp_path / "showcase.glb"
    gltf.write(scenes.showcase(), path, None, Diagnostics(echo=False))
    doc = Gltf(path).json
    assert EXT not in doc.get("extensionsUsed", []) and "extensionsRequired" not in doc


def test_hwb_bytes_unchanged_by_export():
    """Folding works on the export tree, never on the scene."""
    scene = scenes.forest()
    before = to_bytes(scene)
    gltf.build(scene, Diagnostics(echo=False))
    assert to_bytes(scene) == before


def test_an_instanced_gltf_node_comes_back_instanced(tmp_path):
    """A hand-written glTF (unnamed node, one triangle, EXT_mesh_gpu_instancing with TRS) -> .hwb -> glTF."""
    import json
    import struct

    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4")
    rng = np.random.default_rng(5)
    t = rng.uniform(-3, 3, (5, 3)).astype("<f4")
    q = rng.normal(size=(5, 4))
    r = (q / np.linalg.norm(q, axis=1, keepdims=True)).astype("<f4")
    s = np.repeat(rng.uniform(0.5, 2, (5, 1)), 3, axis=1).astype("<f4")
    blob = b"".join(a.tobytes() for a in (positions, t, r, s))
    views, offset = [], 0
    for a in (positions, t, r, s):
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": a.nbytes})
        offset += a.nbytes
    accessors = [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                  "min": [0, 0, 0], "max": [1, 1, 0]},
                 {"bufferView": 1, "componentType": 5126, "count": 5, "type": "VEC3"},
                 {"bufferView": 2, "componentType": 5126, "count": 5, "type": "VEC4"},
                 {"bufferView": 3, "componentType": 5126, "count": 5, "type": "VEC3"}]
    doc = {"asset": {"version": "2.0"}, "extensionsUsed": [EXT], "extensionsRequired": [EXT],
           "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0, "translation": [1, 2, 3],
                      "extensions": {EXT: {"attributes": {"TRANSLATION": 1, "ROTATION": 2, "SCALE": 3}}}}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "accessors": accessors, "bufferViews": views, "buffers": [{"byteLength": len(blob)}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    glb = struct.pack("<III", 0x46546C67, 2, 28 + len(text) + len(blob)) + struct.pack("<II", len(text), 0x4E4F534A) \
        + text + struct.pack("<II", len(blob), 0x004E4942) + blob
    source, hwb, out = tmp_path / "src.glb", tmp_path / "src.hwb", tmp_path / "out.glb"
    source.write_bytes(glb)
    convert(source, hwb, ConvertOptions(), Diagnostics(echo=False))
    convert(hwb, out, ConvertOptions(), Diagnostics(echo=False))
    a, b = Gltf(source), Gltf(out)
    assert [n for n in b.json["nodes"] if EXT in n.get("extensions", {})] == [b.json["nodes"][0]]
    assert len(b.json["nodes"]) == 1
    pa = np.sort(np.concatenate([p for _, _, p in a.mesh_world_positions()]), axis=0)
    pb = np.sort(np.concatenate([p for _, _, p in b.mesh_world_positions()]), axis=0)
    assert pa.shape == pb.shape == (15, 3)
    assert np.abs(pa - pb).max() < 1e-3
    assert validate(out)["issues"]["numErrors"] == 0
