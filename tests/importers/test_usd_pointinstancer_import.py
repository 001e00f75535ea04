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


HALF_TURNS = [(0.7071068, 0, 0.7071068, 0), (0.9238795, 0.3826834, 0, 0), (0.5, 0.5, 0.5, 0.5)]


def _quath_instancer(extra: str = "") -> str:
    orientations = ", ".join(f"({w}, {x}, {y}, {z})" for w, x, y, z in HALF_TURNS)
    return f"""(
    metersPerUnit = 0.01
    startTimeCode = 0
    endTimeCode = 24
    timeCodesPerSecond = 24
)
def PointInstancer "pi" {{
    point3f[] positions = [(10, 0, 0), (20, 0, 0), (30, 0, 0)]
    quath[] orientations = [{orientations}]
    float3[] scales = [(1, 1, 1), (2, 2, 2), (1, 1, 1)]
    int[] protoIndices = [0, 0, 0]
    {extra}
    rel prototypes = </pi/P/m>
    def Scope "P" {{
        def Mesh "m" {{{TRIANGLE}}}
    }}
}}
"""


def test_half_precision_orientations_are_unit_rotations(tmp_path):
    """usd-core builds instance matrices from quath orientations as stored (|q|^2 off 1 by ~1e-4):
    the importer makes them rotations again, so no scale is baked and the mesh is shared."""
    from hwtool.importers import usd
    from hwtool.importers.scenebuild import trs_matrices
    from hwtool.model import Geom, Instance

    from .scene_helpers import walk

    path = write(tmp_path, _quath_instancer())
    diag = Diagnostics(echo=False)
    scene = usd.read(path, ConvertOptions(), diag)
    assert not {"HW-W-NONUNIFORM-SCALE", "HW-W-SHEAR"} & codes(diag)
    instances = sorted((n for n in walk(scene) if isinstance(n, Instance)), key=lambda n: n.name)
    assert [n.name for n in instances] == ["pi#0", "pi#1", "pi#2"]
    assert sum(1 for n in walk(scene) if isinstance(n, Geom)) == 1
    triangle = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)], dtype=np.float64)
    for inst, (w, x, y, z), s, at in zip(instances, HALF_TURNS, (1, 2, 1), (10, 20, 30)):
        q = np.array([x, y, z, w], dtype=np.float16).astype(np.float64)   # what the file holds
        rot = trs_matrices(np.zeros((1, 3)), (q / np.linalg.norm(q))[None], np.ones((1, 3)))[0, :3, :3]
        geom = inst.prototype.children[0]
        drawn = inst.transform.apply_points(geom.transform.apply_points(geom.geometry.decode().positions))
        want = (triangle * s) @ rot.T + (at, 0, 0)
        assert min(np.abs(drawn - np.roll(want, k, axis=0)).max() for k in range(3)) < 1e-4
        assert abs(float(np.linalg.norm(inst.transform.rotation)) - 1.0) < 1e-6


def test_moving_instances_are_animated(tmp_path):
    """Time-sampled positions and orientations: each instance gets its own path (spec 7.4-7.6),
    drawn where usd-core puts it at every time checked."""
    from pxr import Usd

    from hwtool.importers import usd

    from exporters import reference
    from .test_usd_prototype_import import usd_drawn

    moving = _quath_instancer().replace(
        "point3f[] positions = [(10, 0, 0), (20, 0, 0), (30, 0, 0)]",
        "point3f[] positions.timeSamples = { 0: [(10, 0, 0), (20, 0, 0), (30, 0, 0)], "
        "24: [(10, 40, 0), (20, 0, 30), (30, 0, 0)] }").replace(
        "quath[] orientations = [", "quath[] orientations.timeSamples = { 0: [(1, 0, 0, 0), (1, 0, 0, 0), "
        "(1, 0, 0, 0)], 24: [").replace("(0.5, 0.5, 0.5, 0.5)]", "(0.5, 0.5, 0.5, 0.5)] }")
    path = write(tmp_path, moving)
    diag = Diagnostics(echo=False)
    scene = usd.read(path, ConvertOptions(), diag)
    assert "HW-I-USD-INSTANCER" in codes(diag) and "HW-W-USD-INSTANCER" not in codes(diag)
    stage = Usd.Stage.Open(str(path))
    for t in (0.0, 0.3, 0.5, 0.9, 0.99):   # (1.0 s: the looped clip starts again)
        ours = reference.drawn_geoms(scene, t)["m"]
        theirs = [points for points, _ in usd_drawn(stage, t * 24)["m"]]
        assert len(ours) == len(theirs) == 3
        for points in ours:   # usd-core's own (non-unit) half-quaternion matrices: within 1e-2 cm
            assert min(np.abs(np.sort(points, 0) - np.sort(p, 0)).max() for p in theirs) < 1e-2, t


def test_instances_changing_prototype_over_time_keep_the_rest_pose(tmp_path):
    from hwtool.importers import usd

    text = _quath_instancer().replace("int[] protoIndices = [0, 0, 0]",
                                      "int[] protoIndices.timeSamples = { 0: [0, 0, 0], 12: [0, 1, 0] }")
    diag = Diagnostics(echo=False)
    scene = usd.read(write(tmp_path, text), ConvertOptions(), diag)
    assert "HW-W-USD-INSTANCER" in codes(diag)
    from hwtool.model import PPath, PRPath, RPath

    from .scene_helpers import walk
    assert not [n for n in walk(scene) if isinstance(n, (PPath, RPath, PRPath))]


@pytest.mark.parametrize("cycle", ["itself", "ancestor"])
def test_a_prototype_holding_its_instancer_is_not_drawn(tmp_path, cycle):
    """An instancer whose prototype is itself or an ancestor would draw itself for ever (was a
    RecursionError, HW-E-INTERNAL; found by the robustness sweep): that prototype is skipped with
    HW-W-USD-INSTANCER, the other prototypes still drawn."""
    target = "</top/pi>" if cycle == "itself" else "</top>"
    text = f"""
def Xform "top" {{
    def PointInstancer "pi" {{
        point3f[] positions = [(0, 0, 0), (10, 0, 0)]
        int[] protoIndices = [0, 1]
        rel prototypes = [</top/pi/P/a>, {target}]
        def Scope "P" {{
            def Mesh "a" {{{TRIANGLE}}}
        }}
    }}
}}
"""
    src, diag = load(write(tmp_path, text))
    assert "HW-W-USD-INSTANCER" in codes(diag)
    pi = by_name(src, "pi")
    assert [c.name for c in pi.children] == ["pi#0"] and pi.children[0].mesh.name == "a"
