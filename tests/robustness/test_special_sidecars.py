"""Files an input names (glTF buffers and images, USD layers and textures, OBJ libraries and
images) that are pipes or devices are refused, as the input itself is (`formats.input_format`).

Opening a pipe nobody writes waits for ever: a glTF buffer, a USD reference, payload or
sublayer and a USD texture naming one hung hwtool (found by hand; the sweep's mutations only
make the input itself a pipe).  A buffer behind a symlink to /dev/zero, read with
--allow-external, never ended.  Each input is read in a child process with a time bound and an
address-space cap, so that a regression fails its test instead of hanging the run (a reader
stuck opening a pipe inside pxr holds the GIL) or filling this machine's memory.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures"
READ = """
import json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
sys.path.insert(0, sys.argv[2])
from hwtool.api import read_scene
from hwtool.diagnostics import Diagnostics
from hwtool.errors import HwError
from hwtool.options import ConvertOptions
diag = Diagnostics(echo=False)
try:
    read_scene(sys.argv[1], ConvertOptions(allow_external=sys.argv[3] == "1"), diag)
    print(json.dumps({"issues": [[i.code, i.where, i.message] for i in diag.issues]}))
except HwError as exc:
    print(json.dumps({"error": [exc.code, exc.where, exc.message]}))
"""


def _read(path: Path, allow_external: bool = False) -> dict:
    """{"error": [code, where, message]} or {"issues": [[code, where, message], ...]}."""
    proc = subprocess.run([sys.executable, "-c", READ, str(path), str(ROOT), "1" if allow_external else "0"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


def _warned(result: dict, text: str) -> list[tuple[str, str | None]]:
    assert "error" not in result, result
    return [(code, where) for code, where, message in result["issues"] if text in message]


def _gltf(tmp_path, buffer_uri: str | None = None, image_uri: str | None = None) -> Path:
    text = (FIXTURES / "fuzz" / "gltf" / "image_uri_nul_byte_valueerror.gltf").read_text()
    if image_uri is not None:
        text = text.replace('"texture%00.png"', f'"{image_uri}"')
    if buffer_uri is not None:
        start = text.index('"data:application/octet-stream;base64,')
        text = text[:start] + f'"{buffer_uri}"' + text[text.index('"', start + 1) + 1:]
    path = tmp_path / "scene.gltf"
    path.write_text(text)
    return path


def test_gltf_buffer_that_is_a_pipe_is_refused(tmp_path):
    os.mkfifo(tmp_path / "pipe.bin")
    code, where, message = _read(_gltf(tmp_path, buffer_uri="pipe.bin"))["error"]
    assert (code, where) == ("HW-E-GLTF-URI-MISSING", "/buffers/0") and "not a regular file" in message


def test_gltf_buffer_through_a_symlink_to_dev_zero_is_refused_with_allow_external(tmp_path):
    (tmp_path / "zero.bin").symlink_to("/dev/zero")
    code, where, message = _read(_gltf(tmp_path, buffer_uri="zero.bin"), allow_external=True)["error"]
    assert (code, where) == ("HW-E-GLTF-URI-MISSING", "/buffers/0") and "not a regular file" in message


def test_gltf_image_that_is_a_pipe_is_skipped_with_a_warning(tmp_path):
    os.mkfifo(tmp_path / "pipe.png")
    result = _read(_gltf(tmp_path, image_uri="pipe.png"))
    assert _warned(result, "not a regular file") == [("HW-W-GLTF-IMAGE-MISSING", "/images/0")]


TRIANGLE = ('def Mesh "m" {\n    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n'
            '    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]\n}\n')


@pytest.mark.parametrize("arc", ["references", "payload", "sublayer"])
def test_usd_layer_that_is_a_pipe_is_refused(tmp_path, arc):
    os.mkfifo(tmp_path / "pipe.usda")
    if arc == "sublayer":
        text = f'#usda 1.0\n(\n    subLayers = [@./pipe.usda@]\n)\n\n{TRIANGLE}'
    else:
        text = f'#usda 1.0\n\ndef Xform "a" ({arc} = @./pipe.usda@) {{}}\n{TRIANGLE}'
    (tmp_path / "scene.usda").write_text(text)
    code, where, message = _read(tmp_path / "scene.usda")["error"]
    assert (code, where) == ("HW-E-USD-LAYER", "scene.usda")
    assert "'./pipe.usda' is not a regular file" in message


def test_usd_texture_that_is_a_pipe_is_skipped_with_a_warning(tmp_path):
    os.mkfifo(tmp_path / "pipe.png")
    mesh = TRIANGLE.replace('def Mesh "m" {', 'def Mesh "m" (prepend apiSchemas = ["MaterialBindingAPI"]) {\n'
                            '    rel material:binding = </mat>')
    (tmp_path / "scene.usda").write_text(
        '#usda 1.0\n' + mesh + 'def Material "mat" {\n    token outputs:surface.connect = </mat/pbr.outputs:surface>\n'
        '    def Shader "pbr" {\n        uniform token info:id = "UsdPreviewSurface"\n'
        '        color3f inputs:diffuseColor.connect = </mat/tex.outputs:rgb>\n        token outputs:surface\n    }\n'
        '    def Shader "tex" {\n        uniform token info:id = "UsdUVTexture"\n'
        '        asset inputs:file = @./pipe.png@\n        float3 outputs:rgb\n    }\n}\n')
    assert [code for code, _ in _warned(_read(tmp_path / "scene.usda"), "not a regular file")] == [
        "HW-W-USD-TEXTURE"]


def test_obj_library_and_image_that_are_pipes_are_skipped_with_warnings(tmp_path):
    os.mkfifo(tmp_path / "pipe.mtl")
    os.mkfifo(tmp_path / "pipe.png")
    (tmp_path / "good.mtl").write_text("newmtl m\nKd 1 0 0\nmap_Kd pipe.png\n")
    (tmp_path / "scene.obj").write_text("mtllib pipe.mtl\nmtllib good.mtl\nusemtl m\n"
                                        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert sorted(code for code, _ in _warned(_read(tmp_path / "scene.obj"), "pipe.")) == [
        "HW-W-OBJ-MTL", "HW-W-OBJ-TEXTURE"]
