"""MSFT_lod levels that lead back to their node (the node itself, an ancestor, two nodes naming
each other) are dropped with HW-W-GLTF-LOD: the SourceNode graph had a cycle and the build ran for
ever (fixtures/fuzz/gltf/msft_lod_level_is_the_node_itself_hang.gltf, found by hand)."""

from __future__ import annotations

import json

import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.importers.gltf import _Reader
from hwtool.importers.gltf_container import open_asset
from hwtool.options import ConvertOptions


def _lod(index: int, *ids: int) -> dict:
    return {"extensions": {"MSFT_lod": {"ids": list(ids)}}}


@pytest.mark.parametrize("nodes, listed, dropped", [
    ([_lod(0, 0)], [0], 1),                                   # itself
    ([{"children": [1]}, _lod(1, 0)], [0], 1),                # its parent
    ([_lod(0, 1), _lod(1, 0)], [0, 1], 1),                    # each other
    ([_lod(0, 1), {}], [0], 0),                               # a level outside the scene: kept
])
def test_lod_levels_leading_back_are_dropped(tmp_path, nodes, listed, dropped):
    path = tmp_path / "l.gltf"
    path.write_text(json.dumps({"asset": {"version": "2.0"}, "extensionsUsed": ["MSFT_lod"], "scene": 0,
                                "scenes": [{"nodes": listed}], "nodes": nodes}))
    options, diag = ConvertOptions(), Diagnostics(echo=False)
    source = _Reader(open_asset(path, options, diag), options, diag).scene()
    assert sum(i.code == "HW-W-GLTF-LOD" for i in diag.issues) == dropped
    assert not _has_cycle(source.roots)


def _has_cycle(roots) -> bool:
    """Depth-first over children and LOD levels: a node met again while it is still open."""
    state: dict[int, int] = {}                 # 1 open, 2 done
    for root in roots:
        stack = [(root, False)]
        while stack:
            n, leaving = stack.pop()
            if leaving:
                state[id(n)] = 2
                continue
            if state.get(id(n)) == 1:
                return True
            if state.get(id(n)) == 2:
                continue
            state[id(n)] = 1
            stack.append((n, True))
            for m in n.children + n.lod_levels:
                if state.get(id(m)) == 1:
                    return True
                stack.append((m, False))
    return False
