"""The composed-size bound of USD layers (usd_size): references that multiply per level are refused
before usd-core composes them; instanceable references are one prototype, counted once."""

from __future__ import annotations

import pytest

from hwtool.errors import LimitError
from hwtool.importers.usd_size import _Bound, check_composed_size
from hwtool.options import Limits

from .test_usd_import import load, write

Sdf = pytest.importorskip("pxr.Sdf")

MESH = """def Mesh "L0" {
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
}
"""


def _doubling(levels: int, instanceable: bool = False) -> str:
    flag = "instanceable = true\n        " if instanceable else ""
    text = MESH
    for k in range(1, levels + 1):
        text += f"""def Xform "L{k}" {{
    def "a" (
        {flag}references = </L{k - 1}>
    ) {{}}
    def "b" (
        {flag}references = </L{k - 1}>
    ) {{}}
}}
"""
    return text


def _composed(path) -> int:
    """usd-core's own count: the stage's prims and its prototypes' prims."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(path))
    return (sum(1 for _ in stage.Traverse())
            + sum(1 for proto in stage.GetPrototypes() for _ in Usd.PrimRange(proto)))


@pytest.mark.parametrize("instanceable", [False, True])
def test_the_bound_is_what_usd_core_composes(tmp_path, instanceable):
    """On these layers (no variants, no overlapping sublayers) the bound is exact: 16,369 prims
    for 12 doubling levels, 71 when the references are instanceable (one prototype per level)."""
    path = write(tmp_path, _doubling(12, instanceable))
    bound = _Bound(Limits().max_depth)
    assert bound.layer(Sdf.Layer.FindOrOpen(str(path))) + bound.shared == _composed(path)


def test_references_doubling_per_level_are_refused_before_composing(tmp_path):
    """Past the cap, HW-E-LIMIT-NODES before Stage.Open (24 such levels, a 3 KB file, composed
    2^26 prims and the process was killed for memory; fixtures/fuzz/usd); under it, read."""
    path = write(tmp_path, _doubling(12))
    with pytest.raises(LimitError) as err:
        load(path, limits=Limits(max_nodes=16_368))
    assert err.value.code == "HW-E-LIMIT-NODES" and "16,369 prims" in str(err.value)
    check_composed_size(path, Limits(max_nodes=16_369))


def _chain(levels: int) -> str:
    return "".join(f'def Xform "x{k}" {{\n' for k in range(levels)) + MESH + "}\n" * levels


def test_prims_nested_past_max_depth_are_refused_before_composing(tmp_path):
    """The depth is counted, not left to RecursionError (which came at about twice the limit: a
    1,500-deep chain passed a limit of 1,000), and the walk keys prims by Sdf.Path: text keys of
    a 20,000-deep chain, each as long as its depth, took 1.4 GB (MemoryError, found by hand)."""
    path = write(tmp_path, _chain(1500))
    with pytest.raises(LimitError) as err:
        check_composed_size(path, Limits(max_depth=1000))
    assert err.value.code == "HW-E-LIMIT-DEPTH" and "1,000 deep" in err.value.message
    assert err.value.where.startswith("/x0/x1/") and err.value.where.endswith(".../x1000")
    check_composed_size(path, Limits(max_depth=1501))
    path = write(tmp_path, _chain(20_000), "deep.usda")
    with pytest.raises(LimitError, match="10,000 deep"):
        check_composed_size(path, Limits())
