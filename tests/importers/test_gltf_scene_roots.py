"""A glTF scene's root list: a node listed twice, or listed below another listed root, is drawn
once, with a warning (glTF 2.0 3.5.2: roots are unique and MUST NOT be children).  A 2 MB scene
listing one node 1,000,000 times made a copy per listing (minutes, over 1.2 GB; found by hand)."""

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
