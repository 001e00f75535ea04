"""Baking deforming points is bounded by Limits.max_vertices (frames x points), as baking a skinned
mesh was: two time samples far apart make MAX_FRAMES frames whatever the file's size (found by
hand: 1,000 frames of a 2,562-point mesh from a 240 KB file, 570 MB)."""

from __future__ import annotations

import pytest

from hwtool.errors import LimitError
from hwtool.options import Limits

from .test_usd_import import load, write

MESH = """(
    startTimeCode = 0
    endTimeCode = 100000
    timeCodesPerSecond = 24
)
def Mesh "m" {
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points.timeSamples = { 0: [(0, 0, 0), (1, 0, 0), (0, 1, 0)], 100000: [(0, 0, 0), (2, 0, 0), (0, 2, 0)] }
}
"""


def test_deforming_points_past_the_vertex_cap_are_refused(tmp_path):
    path = write(tmp_path, MESH)
    with pytest.raises(LimitError) as err:
        load(path, limits=Limits(max_vertices=2999))      # 1,000 frames of 3 points
    assert (err.value.code, err.value.where) == ("HW-E-LIMIT-FRAMES", "/m")
    load(path, limits=Limits(max_vertices=3000))
