"""glTF/GLB exporter: Khronos validator, structure, animation sampled against the model, determinism."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.exporters import gltf

from . import reference, scenes
from .hw_gltf_eval import Gltf

HERE = Path(__file__).parent
ROOT = HERE.parent.parent


def validator_dir() -> Path | None:
    for base in (ROOT / ".ci", ROOT):
        if (base / "node_modules" / "gltf-validator").is_dir():
            return base
    return None


def validate(path: Path) -> dict:
    """The Khronos glTF-Validator report of `path` (skips when node or the package is absent)."""
    base = validator_dir()
    if shutil.which("node") is None or base is None:
        pytest.skip("node or the npm package gltf-validator is not installed")
    run = subprocess.run(["node", str(HERE / "validate_gltf.mjs"), str(path), str(base)],
                         capture_output=True, text=True, timeout=120, check=True)
    return json.loads(run.stdout)


@pytest.fixture(scope="module")
def showcase_glb(tmp_path_factory):
    path = tmp_path_factory.mktemp("gltf") / "showcase.glb"
    diag = Diagnostics(echo=False)
    stats = gltf.write(scenes.showcase(), path, None, diag)
    return path, stats, diag


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_validator_reports_no_errors_or_warnings(tmp_path, suffix):
    path = tmp_path / f"showcase{suffix}"
    gltf.write(scenes.showcase(), path, None, Diagnostics(echo=False))
    report = validate(path)
    issues = report["issues"]
    assert issues["numErrors"] == 0, issues["messages"]
    assert issues["numWarnings"] == 0, issues["messages"]
    assert report["info"]["animationCount"] == 1
    assert report["info"]["hasTextures"]


def test_structure(showcase_glb):
    path, stats, diag = showcase_glb
    doc = Gltf(path).json
    names = [n.get("name") for n in doc["nodes"]]
    scene = doc["scenes"][0]
    assert scene["name"] == "showcase"
    top = [doc["nodes"][i]["name"] for i in scene["nodes"]]
    assert top == ["spinner", "mover", "scaled", "textured", "detail", "frames", "glow", "lights", "camera"]
    # instancing: both instances draw one shared mesh
    by_name = {n.get("name"): n for n in doc["nodes"]}
    assert by_name["box_a"]["mesh"] == by_name["box_b"]["mesh"]
    # lights: directional and spot kept, ambient dropped with a warning
    lights = doc["extensions"]["KHR_lights_punctual"]["lights"]
    assert [l["type"] for l in lights] == ["directional", "spot"]
    assert any(i.code == "HW-W-EXPORT-DROPPED" and "fill" in i.message for i in diag.issues)
    assert lights[1]["spot"]["outerConeAngle"] == pytest.approx(0.5)
    # one camera, although the AvatarSoul duplicates the TeleportTarget
    assert len(doc["cameras"]) == 1 and by_name["camera"]["camera"] == 0
    # LOD: the node shows the finest level, MSFT_lod lists the coarser one
    detail = by_name["detail"]
    lod_ids = detail["extensions"]["MSFT_lod"]["ids"]
    assert [doc["nodes"][i]["name"] for i in lod_ids] == ["detail.coarse"]
    coverage = detail["extras"]["MSFT_screencoverage"]
    assert len(coverage) == 2 and coverage[0] > coverage[1] > 0
    # the texture keeps the original image bytes
    g = Gltf(path)
    image = doc["images"][0]
    assert g.view_bytes(image["bufferView"]) == scenes.checker_png()
    assert names.count("frame0") == 1 and names.count("frame1") == 1
    assert stats["triangles"] > 0 and stats["lod_nodes"] == 1


def test_units_are_metres(showcase_glb):
    path, _, _ = showcase_glb
    doc = Gltf(path).json
    spinner = next(n for n in doc["nodes"] if n.get("name") == "spinner")
    assert spinner["translation"] == pytest.approx([1.0, 0.0, 0.0])


def _world_positions_match(path, scene, times, tolerance_cm):
    g = Gltf(path)
    worst = 0.0
    for t in times:
        ref = reference.drawn_geoms(scene, t)
        seen = {}
        for node, k, positions in g.mesh_world_positions(t):
            world = g.world_matrices(t)[node]
            if abs(np.linalg.det(world[:3, :3])) < 1e-12:
                continue  # a TLoop frame hidden by a zero scale
            prim = g.json["meshes"][g.json["nodes"][node]["mesh"]]["primitives"][k]
            name = prim["extras"]["name"]
            use = seen.get(name, 0)
            seen[name] = use + 1
            candidates = ref[name]
            best = min(np.abs(c - positions * 100.0).max() for c in candidates)
            worst = max(worst, best)
        assert sorted(seen) == sorted(ref), t
    assert worst < tolerance_cm


def test_animation_matches_the_model_at_50_times(showcase_glb):
    path, stats, _ = showcase_glb
    length = stats["animation_seconds"]
    assert length == pytest.approx(3.0)  # the one-shot path's end; loops repeat inside
    times = np.linspace(0.0, length, 50)
    _world_positions_match(path, scenes.showcase(), times, tolerance_cm=1e-3)


def test_rotation_channel_is_exact_between_keys(showcase_glb):
    """The RPath half-turns are slerped in both HoloWeb and glTF: exact mid-segment too."""
    path, _, _ = showcase_glb
    times = np.array([0.1, 0.37, 0.5, 0.77, 1.3, 1.99])
    _world_positions_match(path, scenes.showcase(), times, tolerance_cm=1e-3)


def test_output_is_deterministic(tmp_path):
    a, b = tmp_path / "a.glb", tmp_path / "b.glb"
    gltf.write(scenes.showcase(), a, None, Diagnostics(echo=False))
    gltf.write(scenes.showcase(), b, None, Diagnostics(echo=False))
    assert a.read_bytes() == b.read_bytes()


def test_gltf_writes_bin_beside_json(tmp_path):
    path = tmp_path / "scene.gltf"
    gltf.write(scenes.showcase(), path, None, Diagnostics(echo=False))
    doc = json.loads(path.read_text())
    assert doc["buffers"][0]["uri"] == "scene.bin"
    assert (tmp_path / "scene.bin").stat().st_size == doc["buffers"][0]["byteLength"]


def test_geoms_directly_under_roots_and_several_roots(tmp_path):
    from hwtool.model import HRoot, Scene, UniverseCoord

    p, t, n = scenes.box()
    a = HRoot(name="a", children=[scenes.geom(p, t, normals=n, name="left")])
    b = HRoot(name="b", position=UniverseCoord.of(250, 0, 0), children=[scenes.geom(p, t, normals=n, name="right")])
    path = tmp_path / "roots.glb"
    gltf.write(Scene([a, b]), path, None, Diagnostics(echo=False))
    g = Gltf(path)
    names = [g.json["nodes"][i]["name"] for i in g.scene_nodes()]
    assert names == ["a", "b"]
    world = {g.json["nodes"][i].get("name"): m for i, m in g.world_matrices(0.0).items()}
    assert world["right"][:3, 3] - world["left"][:3, 3] == pytest.approx([2.5, 0.0, 0.0])
    assert validate(path)["issues"]["numErrors"] == 0


def test_bytes_do_not_depend_on_the_hash_seed(tmp_path):
    import os
    import subprocess
    import sys

    code = ("import sys; from exporters import scenes; from hwtool.exporters import gltf; "
            "from hwtool.diagnostics import Diagnostics; "
            "gltf.write(scenes.showcase(), sys.argv[1], None, Diagnostics(echo=False))")
    outputs = []
    for seed in ("1", "12345"):
        out = tmp_path / f"s{seed}.glb"
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(HERE.parent) + os.pathsep + str(ROOT)}
        subprocess.run([sys.executable, "-c", code, str(out)], check=True, env=env, cwd=tmp_path, timeout=300)
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]


def test_color_and_opacity_animation_as_animation_pointer(showcase_glb):
    """Colorer (looping forward + backward) and Opacator (one-shot) on one Geom: a base color channel."""
    from hwtool.model import animation as anim

    path, _, _ = showcase_glb
    g = Gltf(path)
    doc = g.json
    assert "KHR_animation_pointer" in doc["extensionsUsed"]
    glow = next(n for n in doc["nodes"] if n.get("name") == "glow")
    material = doc["meshes"][glow["mesh"]]["primitives"][0]["material"]
    assert doc["materials"][material]["alphaMode"] == "BLEND"
    pointer = f"/materials/{material}/pbrMetallicRoughness/baseColorFactor"
    anim0 = doc["animations"][0]
    channel = next(c for c in anim0["channels"]
                   if c["target"].get("extensions", {}).get("KHR_animation_pointer", {}).get("pointer") == pointer)
    sampler = anim0["samplers"][channel["sampler"]]
    root = scenes.showcase().roots[0]
    group = next(c for c in root.children if c.name == "glow")
    colorer, fade_group = group.children[0], group.children[1]
    opacator = fade_group.children[0]
    for t in np.linspace(0.0, 3.0, 31):
        value = g.sample(sampler, "pointer", float(t))
        rgb = anim.value_at(colorer, anim.alpha(colorer, t))
        a = anim.value_at(opacator, anim.alpha(opacator, t))
        assert value == pytest.approx([*rgb, a], abs=1e-5), t


def test_gltf_on_stdout_is_self_contained(fixtures_dir):
    from click.testing import CliRunner

    from hwtool.cli import main as cli_main

    result = CliRunner().invoke(cli_main, ["convert", str(fixtures_dir / "cg" / "cube.cg"), "-o", "-", "-f", "gltf"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    assert doc["meshes"][0]["primitives"][0]["mode"] == 4


def test_hostile_structure_fails_cleanly(tmp_path):
    """A prototype that instances itself is not expanded; a scene too deep is one LimitError."""
    from hwtool.errors import LimitError
    from hwtool.model import Group, HRoot, Instance, Prototype, Scene

    p, t, n = scenes.box()
    proto = Prototype(name="loop", children=[scenes.geom(p, t, normals=n, name="box")])
    proto.children.append(Group(name="inner", children=[Instance(name="again", prototype=proto)]))
    diag = Diagnostics(echo=False)
    gltf.write(Scene([HRoot(children=[proto, Instance(name="use", prototype=proto)])]), tmp_path / "a.glb",
               None, diag)
    assert any(i.code == "HW-W-EXPORT-INSTANCE-CYCLE" for i in diag.issues)
    deep = Group(name="leaf")
    for k in range(2000):
        deep = Group(name=f"g{k}", children=[deep])
    with pytest.raises(LimitError):
        gltf.write(Scene([HRoot(children=[deep])]), tmp_path / "b.glb", None, Diagnostics(echo=False))
    assert not (tmp_path / "b.glb").exists()


@pytest.mark.parametrize("name, fmt, magic", [("out.dat", "glb", b"glTF"), ("out.glb", "gltf", b"{")])
def test_the_stated_format_wins_over_the_extension(tmp_path, name, fmt, magic):
    """`convert -f glb` writes binary glTF and `-f gltf` JSON (+ .bin), whatever the name says."""
    from click.testing import CliRunner

    from hwtool.binary.writer import to_bytes
    from hwtool.cli import main as cli_main
    src = tmp_path / "in.hwb"
    src.write_bytes(to_bytes(scenes.showcase()))
    result = CliRunner().invoke(cli_main, ["convert", str(src), "-o", str(tmp_path / name), "-f", fmt])
    assert result.exit_code == 0, result.output
    assert (tmp_path / name).read_bytes()[:len(magic)] == magic
    assert (tmp_path / "out.bin").exists() == (fmt == "gltf")
