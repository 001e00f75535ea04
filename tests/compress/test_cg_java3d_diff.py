"""Differential test against Java 3D's decoder: random valid streams (every command
kind, bundled and standalone normals/colors, references, wraps) decode identically.

Live: runs the harness once on a multi-object .cg; skips when Java 3D is absent.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from hwtool.compress.cgfile import build_cg
from hwtool.compress.decoder import decode_bytes

CG = Path(__file__).resolve().parents[2] / "fixtures" / "cg"

def _load(name):
    spec = importlib.util.spec_from_file_location(name, CG / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _load("make_goldens")
RANDOM = _load("random_streams")
valid_streams = RANDOM.valid_streams

def test_generated_streams_are_valid_and_varied():
    streams = valid_streams(30)
    kinds = set()
    for cg in streams:
        d = decode_bytes(cg.data, events=True)
        kinds |= {e.kind for e in d.events}
    assert kinds == {"vertex", "ref"}
    assert {int(cg.buffer_type) for cg in streams} == {0, 1, 2}


def assert_like_java3d(cg, golden: dict, label: str):
    """hwtool's decode of `cg` equals Java 3D's (arrays from make_goldens.java3d_objects)."""
    d = decode_bytes(cg.data, cg.buffer_type)
    order = d.vertex_order
    np.testing.assert_array_equal(d.replacement_codes, golden["codes"], err_msg=label)
    np.testing.assert_array_equal(d.positions_fixed[order], golden["pos"], err_msg=label)
    if "normals" in golden:
        np.testing.assert_array_equal(d.normals[order].astype(np.float32), golden["normals"], err_msg=label)
    if "colors" in golden:
        k = golden["colors"].shape[1]
        np.testing.assert_array_equal(d.colors_fixed[order][:, :k], golden["colors"], err_msg=label)
    if "tri_pos" in golden:
        np.testing.assert_array_equal(d.positions_fixed[d.triangles], golden["tri_pos"], err_msg=label)
        assert len(d.points) == len(d.lines) == 0
    elif "points" in golden:
        np.testing.assert_array_equal(d.positions_fixed[d.points], golden["pos"][golden["points"]], err_msg=label)
    else:
        np.testing.assert_array_equal(d.positions_fixed[d.lines], golden["pos"][golden["line_segments"]],
                                      err_msg=label)
    # the harness's decode-order triangles are Java 3D's own strip conversion
    assert int(golden["crosscheck"]) >= 0, label
    return int(golden["crosscheck"]) > 0


def test_committed_random_streams_match_java3d():
    from hwtool.compress.cgfile import parse_cg
    streams = parse_cg((CG / "random_streams.cg").read_bytes()).objects
    flat = dict(np.load(CG / "random_streams.j3d.npz"))
    assert len(streams) == json.loads((CG / "manifest.json").read_text())["random"]["objects"]
    for k, cg in enumerate(streams):
        golden = {key.split("/", 1)[1]: a for key, a in flat.items() if key.split("/", 1)[0] == str(k)}
        assert_like_java3d(cg, golden, f"object {k}")
    # the committed streams are the generator's (so the file documents itself)
    fresh = valid_streams(len(streams), seed=json.loads((CG / "manifest.json").read_text())["random"]["seed"])
    assert [c.data for c in fresh] == [c.data for c in streams]


def test_live_java3d_decodes_random_streams_like_hwtool(java3d, tmp_path):
    streams = valid_streams(120, seed=7)
    path = tmp_path / "random.cg"
    path.write_bytes(build_cg(streams))
    obj, vlog = tmp_path / "random.obj", tmp_path / "random.vlog"
    java3d("decompress", path, obj, "--fixed", "--vertex-log", vlog)
    objects = GEN.java3d_objects(obj.read_text(), vlog.read_text())
    assert len(objects) == len(streams)
    crosschecked = sum(assert_like_java3d(cg, golden, f"object {k}")
                       for k, (cg, golden) in enumerate(zip(streams, objects)))
    assert crosschecked >= len(streams) // 2
