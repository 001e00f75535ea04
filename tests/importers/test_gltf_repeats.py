"""What a glTF file names many times is made once (both found by hand).

A scene's root list: a node listed twice, or listed below another listed root, is drawn once,
with a warning (glTF 2.0 3.5.2: roots are unique and MUST NOT be children); a 2 MB scene listing
one node 1,000,000 times made a copy per listing (minutes, over 1.2 GB).  An image sampled by
many samplers alike is one texture."""

from __future__ import annotations

import json

import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.importers.gltf import _Reader
from hwtool.importers.gltf_container import open_asset
from hwtool.options import ConvertOptions


def _roots(tmp_path, nodes: list[dict], listed: list[int]):
    path = tmp_path / "s.gltf"
    path.write_text(json.dumps({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": listed}],
                                "nodes": nodes}))
    options, diag = ConvertOptions(), Diagnostics(echo=False)
    roots = _Reader(open_asset(path, options, diag), options, diag)._roots()
    return roots, [i.message for i in diag.issues if i.code == "HW-W-GLTF-SCENE-ROOTS"]


CHAIN = [{"children": [1]}, {"children": [2]}, {}, {}]   # 0 > 1 > 2, and 3 alone


@pytest.mark.parametrize("listed, roots, warned", [
    ([0, 3], [0, 3], 0),
    ([0] * 1000 + [3, 3], [0, 3], 1),     # repeats: once each
    ([0, 2, 1, 3], [0, 3], 1),            # 1 and 2 are drawn under 0 already
    ([1], [1], 0),                        # a child listed without its parent is still drawn
    ([2, 1], [1], 1),
])
def test_each_root_is_drawn_once(tmp_path, listed, roots, warned):
    got, warnings = _roots(tmp_path, CHAIN, listed)
    assert got == roots and len(warnings) == warned, warnings


def test_an_image_sampled_by_many_samplers_alike_is_one_texture(tmp_path):
    """A texture is one per image and sampling (wrap s, wrap t, filter), not per sampler index:
    10,000 samplers of one image made 10,000 copies of its bytes (found by hand)."""
    import base64

    png = base64.b64encode(b"\x89PNG\r\n\x1a\n" + bytes(64)).decode()
    n = 10_000
    doc = {"asset": {"version": "2.0"}, "images": [{"uri": f"data:image/png;base64,{png}"}],
           "samplers": [{"wrapS": 33071} if k == 7 else {} for k in range(n)],
           "textures": [{"source": 0, "sampler": k} for k in range(n)],
           "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": k}}} for k in range(n)]}
    path = tmp_path / "t.gltf"
    path.write_text(json.dumps(doc))
    options, diag = ConvertOptions(), Diagnostics(echo=False)
    reader = _Reader(open_asset(path, options, diag), options, diag)
    assert [(t.wrap_s, t.wrap_t) for t in reader.textures] == [("repeat", "repeat"), ("clamp", "repeat")]
    assert {m.texture for m in reader.materials} == {0, 1}
