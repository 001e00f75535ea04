"""USD PointInstancer import: masks, prototype transforms, per-instance names, one-mesh prototypes (spec 9.1)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hwtool.api import convert
from hwtool.diagnostics import Diagnostics
from hwtool.options import ConvertOptions

from .test_usd_import import by_name, codes, load, write

pytest.importorskip("pxr")

TRIANGLE = """
                int[] faceVertexCounts = [3]
                int[] faceVertexIndices = [0, 1, 2]
                point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
"""


def _instancer(prototype_body: str, extra: str = "") -> str:
    return f"""
def PointInstancer "pi" (
    customData = {{ dictionary holoweb = {{ string[] instanceNames = ["", "beta", ""] }} }}
)
{{
    point3f[] positions = [(10, 0, 0), (20, 0, 0), (30, 0, 0)]
    int[] protoIndices = [0, 0, 0]
    int64[] ids = [0, 1, 2]
    {extra}
    rel prototypes = </pi/P/a>
    def Scope "P" {{
        def Xform "a" {{
            double3 xformOp:translate = (0, 5, 0)
            uniform token[] xformOpOrder = ["xformOp:translate"]
{prototype_body}
        }}
    }}
}}
"""


def test_mask_and_prototype_transform(tmp_path):
    """invisibleIds hide instances (the others keep their place); the prototype root's own
    transform applies once."""
    src, diag = load(write(tmp_path, _instancer(f'def Mesh "m" {{{TRIANGLE}}}', "int64[] invisibleIds = [1]")))
    pi = by_name(src, "pi")
    assert [c.name for c in pi.children] == ["pi#0", "pi#2"]
    assert [tuple(c.matrix[:3, 3]) for c in pi.children] == [(10, 5, 0), (30, 5, 0)]
    assert "HW-W-USD-INSTANCER" not in codes(diag)


def test_one_mesh_prototype_is_drawn_by_each_instance(tmp_path):
    """A prototype that is only transforms over one mesh: each instance draws the mesh itself
    (as EXT_mesh_gpu_instancing does), named from customData where given."""
    src, _ = load(write(tmp_path, _instancer(f'def Mesh "m" {{{TRIANGLE}}}')))
    pi = by_name(src, "pi")
    assert [c.name for c in pi.children] == ["pi#0", "beta", "pi#2"]
    assert all(not c.children for c in pi.children)
    assert len({id(c.mesh) for c in pi.children}) == 1 and pi.children[0].mesh.name == "m"


def test_a_prototype_of_several_meshes_is_one_shared_mesh(tmp_path):
    """Meshes below the prototype root are gathered, with their transforms relative to it, into one
    mesh that every instance draws (one Prototype, its Geoms named like the meshes, spec 9.1); the
    root's own transform stays on each instance."""
    body = f"""def Mesh "m" {{{TRIANGLE}}}
            def Xform "up" {{
                double3 xformOp:translate = (0, 0, 7)
                uniform token[] xformOpOrder = ["xformOp:translate"]
                def Mesh "n" {{{TRIANGLE}}}
            }}"""
    src, _ = load(write(tmp_path, _instancer(body)))
    pi = by_name(src, "pi")
    assert [c.name for c in pi.children] == ["pi#0", "beta", "pi#2"]
    assert all(not c.children for c in pi.children) and len({id(c.mesh) for c in pi.children}) == 1
    mesh = pi.children[0].mesh
    assert mesh.name == "a" and [p.name for p in mesh.primitives] == ["m", "n"]
    assert np.allclose(mesh.primitives[1].positions, np.array(mesh.primitives[0].positions) + (0, 0, 7))
    assert np.allclose(pi.children[1].matrix[:3, 3], (20, 5, 0))


def test_instancer_comes_out_of_gltf_as_gpu_instancing(tmp_path):
    """USD PointInstancer -> .hwb -> glTF: the instances are one EXT_mesh_gpu_instancing node."""
    src = write(tmp_path, _instancer(f'def Mesh "m" {{{TRIANGLE}}}'))
    hwb, out = tmp_path / "pi.hwb", tmp_path / "pi.gltf"
    convert(src, hwb, ConvertOptions(), Diagnostics(echo=False))
    convert(hwb, out, ConvertOptions(), Diagnostics(echo=False))
    doc = json.loads(out.read_text())
    instanced = [n for n in doc["nodes"] if "EXT_mesh_gpu_instancing" in n.get("extensions", {})]
    # the named instance keeps a node of its own (glTF has nowhere for its name)
    assert len(instanced) == 1 and instanced[0]["name"] == "pi"
    assert sum(1 for n in doc["nodes"] if n.get("name") == "beta") == 1


@pytest.mark.parametrize("value", ['int instanceNames = 7', 'string instanceNames = "x"',
                                   'dictionary instanceNames = { int a = 1 }', 'int[] instanceNames = [1, 2]'])
def test_names_of_the_wrong_type_are_ignored(tmp_path, value):
    text = _instancer(f'def Mesh "m" {{{TRIANGLE}}}').replace('string[] instanceNames = ["", "beta", ""]', value)
    src, diag = load(write(tmp_path, text))
    names = [c.name for c in by_name(src, "pi").children]
    assert len(names) == 3 and names[0] == "pi#0" and not diag.errors
