"""Nested Prototypes multiply when expanded ("billion laughs", hwtool/model/expansion.py).

The corpus file is 100 nodes that draw 10^9: exporters and the preview walk
each Instance's prototype once per use, so they are refused up front with
HW-E-LIMIT-NODES; the count itself never expands anything.
"""

from __future__ import annotations

import pytest

from hwtool.api import read_scene, write_scene
from hwtool.errors import HwError
from hwtool.model import Geom, Group, HRoot, Instance, Prototype
from hwtool.model.expansion import check_expansion, expanded_size

from .harness import FIXTURES

BOMB = FIXTURES / "fuzz" / "hwt" / "instances_nested_9_deep_expand_1e9_hang.hwt"


def _nested(levels: int, fan: int):
    protos = [Prototype(name="p0", children=[Geom(name="g")])]
    for k in range(1, levels + 1):
        protos.append(Prototype(name=f"p{k}", children=[Instance(name=f"i{j}", prototype=protos[-1])
                                                       for j in range(fan)]))
    return HRoot(name="w", children=protos + [Instance(name="top", prototype=protos[-1])])


def _brute(node) -> int:
    """The expanded count by expanding (small graphs only)."""
    kids = list(node.children) if hasattr(node, "children") else []
    if isinstance(node, Instance) and node.prototype is not None:
        kids += node.prototype.children
    return 1 + sum(_brute(k) for k in kids)


@pytest.mark.parametrize("levels,fan", [(0, 1), (1, 3), (3, 4), (4, 2)])
def test_expanded_size_counts_every_use(levels, fan):
    root = _nested(levels, fan)
    assert expanded_size([root]) == (_brute(root), None)


def test_expanded_size_stops_past_the_cap():
    total, node = expanded_size([_nested(9, 10)], cap=1000)
    assert total > 1000 and isinstance(node, (Instance, Prototype, HRoot))


def test_shared_groups_and_a_cycle_are_counted_without_looping():
    shared = Group(name="s", children=[Geom()])
    root = HRoot(children=[Group(children=[shared]), Group(children=[shared])])
    assert expanded_size([root]) == (1 + 2 * (1 + 2), None)
    proto = Prototype(name="loop")
    proto.children.append(Instance(prototype=proto))     # readers refuse this; models built in code may not
    assert expanded_size([HRoot(children=[proto])])[0] == 4   # HRoot, loop, its Instance, that again once


@pytest.mark.parametrize("output", ["glb", "usda", "obj"])
def test_the_corpus_bomb_is_refused_before_export(tmp_path, output):
    with pytest.raises(HwError) as info:
        write_scene(read_scene(BOMB), tmp_path / f"out.{output}")
    assert info.value.code == "HW-E-LIMIT-NODES" and info.value.where
    assert not any(tmp_path.iterdir())


def test_the_corpus_bomb_is_refused_by_the_preview():
    from hwtool.preview.session import Previewer
    with pytest.raises(HwError) as info:
        Previewer(read_scene(BOMB))
    assert info.value.code == "HW-E-LIMIT-NODES"


def test_the_cap_is_exact():
    root = _nested(3, 4)
    total = _brute(root)
    check_expansion([root], total)
    with pytest.raises(HwError) as info:
        check_expansion([root], total - 1)
    assert info.value.code == "HW-E-LIMIT-NODES"
