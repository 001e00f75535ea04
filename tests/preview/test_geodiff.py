"""The geometric half of `hwtool diff` on plain frames: distances, normals, degenerate faces, animation length."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.model import PPath, RPath, Scene, Waveform
from hwtool.preview import geodiff
from hwtool.preview.frame import Frame, Mesh

from preview_scenes import box_arrays, world


def _frame(*arrays):
    return Frame([Mesh(positions=np.asarray(p, dtype=float), triangles=np.asarray(t)) for p, t in arrays])


def _grid(n=20, size=100.0, z=0.0):
    xs = np.linspace(-size / 2, size / 2, n + 1)
    gx, gy = np.meshgrid(xs, xs)
    p = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)
    idx = np.arange(gx.size).reshape(gx.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return p, np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])


EMPTY = Scene([])


def test_identical_surfaces_are_zero_apart_even_with_large_and_small_faces_side_by_side():
    box = box_arrays((150.0, 4.0, 150.0))
    grid = _grid(40, 30.0, z=2.0)
    out = geodiff.compare(_frame(box, grid), _frame(box, grid), EMPTY, EMPTY)["surface"]
    assert out["hausdorff"] == 0.0 and out["mean_distance"] == 0.0
    assert out["normal_angle_deg"]["max"] == 0.0


def test_a_float32_copy_has_the_same_normals():
    """A sample on an edge or corner is as near to every face there; against the same mesh
    rounded to float32 (an export), the best-aligned of those is compared, not whichever
    face the rounding put a hair nearer (that read a mean of 1.2 degrees on the bunny)."""
    import trimesh
    ball = trimesh.creation.icosphere(4, radius=20.0)
    p = np.asarray(ball.vertices) + [1234.5, -321.0, 77.0]   # away from the origin: coarser float32
    t = np.asarray(ball.faces)
    out = geodiff.compare(_frame((p, t)), _frame((p.astype(np.float32).astype(float), t)), EMPTY, EMPTY)
    angles = out["surface"]["normal_angle_deg"]
    assert out["surface"]["hausdorff_rel"] < 1e-6
    assert angles["p95"] < 0.01 and angles["max"] < 0.5


def test_a_parallel_offset_is_measured_exactly():
    a = _grid(10, 100.0, z=0.0)
    b = _grid(13, 100.0, z=2.5)  # other triangulation, 2.5 cm above
    out = geodiff.compare(_frame(a), _frame(b), EMPTY, EMPTY)["surface"]
    assert out["hausdorff"] == pytest.approx(2.5, rel=1e-6)
    assert out["mean_distance"] == pytest.approx(2.5, rel=1e-6)
    assert out["hausdorff_rel"] == pytest.approx(2.5 / out["bbox_diagonal"])
    assert out["normal_angle_deg"]["max"] == pytest.approx(0.0, abs=1e-6)


def test_a_bump_is_its_height_one_way_and_flipped_faces_count_180_degrees():
    a = _grid(10, 100.0)
    p, t = _grid(10, 100.0)
    p = p.copy()
    p[np.argmin(np.linalg.norm(p, axis=1)), 2] = 7.0  # the centre vertex raised
    out = geodiff.compare(_frame(a), _frame((p, t)), EMPTY, EMPTY)["surface"]
    assert out["hausdorff_b_to_a"] == pytest.approx(7.0) and out["hausdorff"] == pytest.approx(7.0)
    assert out["hausdorff_a_to_b"] < 7.0
    flipped = geodiff.compare(_frame(a), _frame((a[0], a[1][:, ::-1])), EMPTY, EMPTY)["surface"]
    assert flipped["hausdorff"] == 0.0 and flipped["normal_angle_deg"]["mean"] == pytest.approx(180.0)


def test_degenerate_faces_and_empty_sides():
    p, t = _grid(4, 10.0)
    degenerate = np.concatenate([t, [[0, 0, 1], [2, 2, 2]]])
    out = geodiff.compare(_frame((p, t)), _frame((p, degenerate)), EMPTY, EMPTY)
    assert out["surface"]["hausdorff"] == 0.0 and out["b"]["triangles"] == len(t) + 2
    assert geodiff.compare(_frame((p, t)), Frame([]), EMPTY, EMPTY)["surface"] is None


@pytest.mark.parametrize("op, end", [
    (PPath(points=[(0, 0, 0, 0), (1, 1, 0, 0)], forward_time=3.0, time_zero=1.0, phase=0.5,
           waveform=Waveform.ONE_SHOT_FORWARD), 4.5),
    (RPath(points=[(0, 0, 0, 0, 1), (1, 0, 0, 0, 1)], forward_time=2.0, forward_wait=1.0, backward_time=4.0,
           backward_wait=0.5, waveform=Waveform.LOOP_FORWARD_BACKWARD), 7.5),
    (PPath(points=[(0, 0, 0, 0), (1, 1, 0, 0)], backward_time=2.0, backward_wait=1.0,
           waveform=Waveform.LOOP_BACKWARD), 3.0),
])
def test_animation_length_is_the_end_of_the_first_cycle(op, end):
    from hwtool.model import Flags, Group
    scene = world(Group(flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM, children=[op]))
    assert geodiff.animation_length(scene) == pytest.approx(end)
