"""Conformance: hwtool decodes every Java 3D golden stream vertex for vertex like Java 3D.

The goldens in fixtures/cg/ were made by Java 3D's compressor and decoded by Java
3D's decoder (fixtures/cg/make_goldens.py); a live test regenerates one of them.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from hwtool.compress.cgfile import parse_cg
from hwtool.compress.decoder import decode, decode_bytes

CG = Path(__file__).resolve().parents[2] / "fixtures" / "cg"
MANIFEST = json.loads((CG / "manifest.json").read_text())
STREAM_CASES = sorted(k for k, v in MANIFEST["cases"].items() if "stream_of" not in v)
REBUFFERED = sorted(k for k, v in MANIFEST["cases"].items() if "stream_of" in v)


def _generator():
    spec = importlib.util.spec_from_file_location("make_goldens", CG / "make_goldens.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _generator()


def hwtool_arrays(d, like: dict) -> dict:
    """hwtool's decode in the shape of the golden arrays (event order, then triangles)."""
    order = d.vertex_order
    out = {"codes": d.replacement_codes.astype(np.int8), "pos": d.positions_fixed[order]}
    if "normals" in like:
        out["normals"] = d.normals[order].astype(np.float32)
    if "colors" in like:
        out["colors"] = d.colors_fixed[order][:, :like["colors"].shape[1]]
    if "tri_pos" in like:
        t = d.triangles
        out["tri_pos"] = d.positions_fixed[t]
        if "tri_normals" in like:
            out["tri_normals"] = d.normals[t].astype(np.float32)
        if "tri_colors" in like:
            out["tri_colors"] = d.colors_fixed[t][..., :like["tri_colors"].shape[2]]
    return out


def golden_shapes(case: dict) -> dict:
    """Which arrays a digest-only golden has (from the stream's header)."""
    present = case["header"]["bufferDataPresent"]
    like = {"codes": None, "pos": None, "tri_pos": None}
    if present & 1:
        like["normals"] = like["tri_normals"] = None
    if present & 2:
        k = 4 if present & 4 else 3
        like["colors"] = np.zeros((0, k))
        like["tri_colors"] = np.zeros((0, 0, k))
    return like


@pytest.mark.parametrize("name", STREAM_CASES)
def test_decode_matches_java3d(name):
    case = MANIFEST["cases"][name]
    cgf = parse_cg((CG / f"{name}.cg").read_bytes())
    assert len(cgf.objects) == 1 and cgf.version == (1, 0, 2)
    cg = cgf.objects[0]
    assert int(cg.buffer_type) == case["header"]["bufferType"]
    assert len(cg.data) == case["header"]["size"]
    d = decode(cg)
    assert d.bits_used == 8 * len(cg.data)
    if case["arrays"]:
        golden = dict(np.load(CG / case["arrays"]))
        mine = hwtool_arrays(d, golden)
        assert sorted(mine) == sorted(golden)
        for key in golden:
            assert mine[key].shape == golden[key].shape, key
            np.testing.assert_array_equal(mine[key], golden[key], err_msg=key)
    else:
        like = golden_shapes(case)
        mine = hwtool_arrays(d, like)
        assert len(mine["codes"]) == case["events"] and len(mine["tri_pos"]) == case["triangles"]
        assert GEN.digest(mine) == case["digest"]


@pytest.mark.parametrize("name", REBUFFERED)
def test_point_and_line_buffers_match_java3d(name):
    case = MANIFEST["cases"][name]
    data = parse_cg((CG / f"{case['stream_of']}.cg").read_bytes()).objects[0].data
    d = decode_bytes(data, case["buffer_type"])
    golden = dict(np.load(CG / case["arrays"]))
    np.testing.assert_array_equal(d.replacement_codes, golden["codes"])
    np.testing.assert_array_equal(d.positions_fixed[d.vertex_order], golden["pos"])
    if case["buffer_type"] == 0:
        np.testing.assert_array_equal(d.positions_fixed[d.points], golden["pos"][golden["points"]])
        assert len(d.triangles) == 0 and len(d.lines) == 0
    else:
        np.testing.assert_array_equal(d.positions_fixed[d.lines], golden["pos"][golden["line_segments"]])
        assert len(d.triangles) == 0 and len(d.points) == 0


def test_goldens_cover_the_edge_cases():
    """The golden set exercises every kind of data Java 3D can write."""
    seen_normals = seen_alpha = seen_refs = seen_special = seen_wraps = 0
    for name in STREAM_CASES:
        if name.startswith("bunny"):
            continue
        cg = parse_cg((CG / f"{name}.cg").read_bytes()).objects[0]
        d = decode(cg, events=True)
        seen_refs += sum(e.kind == "ref" for e in d.events)
        if d.normal_codes is not None:
            seen_normals += 1
            seen_special += int((d.normal_codes[:, 0] >= 6).sum())
        if d.colors is not None and d.colors.shape[1] == 4:
            seen_alpha += 1
        seen_wraps += len({tuple(c) for c in d.normal_codes[:, :2]}) if d.normal_codes is not None else 0
    assert seen_normals >= 5 and seen_alpha >= 3 and seen_refs > 100 and seen_special > 0 and seen_wraps > 40


def test_live_java3d_regenerates_a_golden(java3d, tmp_path):
    """A stream Java 3D writes now decodes in hwtool exactly like in Java 3D."""
    mesh_dir = tmp_path / "meshes"
    import subprocess
    import sys
    harness_dir = GEN.SHARED / "peers" / "java3d"
    subprocess.run([sys.executable, str(harness_dir / "tests" / "gen_meshes.py"), str(mesh_dir)],
                   check=True, capture_output=True)
    name = "sphere_cn"
    case = MANIFEST["cases"][name]
    out = tmp_path / f"{name}.cg"
    java3d("compress", mesh_dir / case["source"], out, *case["options"])
    # (Java 3D's Stripifier is not deterministic across JVM runs, so the bytes may differ
    # from the committed golden; what must hold is that hwtool decodes them like Java 3D.)
    assert parse_cg(out.read_bytes()).objects[0].data[:1] == b"\x19"
    golden = GEN.decode_with_java3d(harness_dir / "run.sh", tmp_path, name, out)
    d = decode(parse_cg(out.read_bytes()).objects[0])
    mine = hwtool_arrays(d, golden)
    for key in golden:
        np.testing.assert_array_equal(mine[key], golden[key], err_msg=key)
