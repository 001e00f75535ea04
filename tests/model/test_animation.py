"""Elemental animation semantics (spec 7.1-7.13, 10.3.3), pinned at every corner."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hwtool.errors import ValidationError
from hwtool.model import (LOD, Colorer, Opacator, PPath, PRPath, RPath, Scaler, TLoop, Waveform, quat)
from hwtool.model.animation import (alpha, alpha_array, continuous_time_zero, lod_child, movie_frame,
                                    operator_transform, resumed_time_zero, tloop_index, value_at)

# start = time_zero + phase = 11; F = 2, Wf = 1, B = 4, Wb = 0.5
TIMING = dict(time_zero=10.0, phase=1.0, forward_time=2.0, forward_wait=1.0, backward_time=4.0,
              backward_wait=0.5)

CORNERS = {
    Waveform.ONE_SHOT_FORWARD: [(-1e9, 0), (10.9, 0), (11, 0), (12, 0.5), (12.999, 0.9995), (13, 1),
                                (13.5, 1), (1e9, 1)],
    Waveform.ONE_SHOT_BACKWARD: [(-1e9, 1), (10.9, 1), (11, 1), (13, 0.5), (15, 0), (16, 0), (1e9, 0)],
    Waveform.ONE_SHOT_FORWARD_BACKWARD: [(0, 0), (11, 0), (12, 0.5), (13, 1), (13.5, 1), (14, 1), (16, 0.5),
                                         (18, 0), (18.5, 0), (1e9, 0)],
    Waveform.LOOP_FORWARD: [(0, 0), (11, 0), (12, 0.5), (13, 1), (13.75, 1), (14, 0), (15, 0.5), (17, 0),
                            (11 + 3 * 1000 + 1, 0.5)],
    Waveform.LOOP_BACKWARD: [(0, 1), (11, 1), (13, 0.5), (15, 0), (15.25, 0), (15.5, 1), (17.5, 0.5),
                             (11 + 4.5 * 1000 + 2, 0.5)],
    Waveform.LOOP_FORWARD_BACKWARD: [(0, 0), (11, 0), (12, 0.5), (13, 1), (13.5, 1), (14, 1), (16, 0.5),
                                     (18, 0), (18.25, 0), (18.5, 0), (19.5, 0.5), (11 + 7.5 * 100 + 1, 0.5)],
}


@pytest.mark.parametrize("waveform", list(Waveform), ids=lambda w: w.name)
def test_waveform_corners(waveform):
    op = TLoop(waveform=waveform, **TIMING)
    for t, expected in CORNERS[waveform]:
        assert alpha(op, t) == pytest.approx(expected, abs=1e-12), (waveform.name, t)
    ts = np.array([t for t, _ in CORNERS[waveform]])
    assert np.allclose(alpha_array(op, ts), [e for _, e in CORNERS[waveform]], atol=1e-12)


@pytest.mark.parametrize("waveform,before,after", [
    (Waveform.ONE_SHOT_FORWARD, 0, 1), (Waveform.ONE_SHOT_BACKWARD, 1, 0),
    (Waveform.ONE_SHOT_FORWARD_BACKWARD, 0, 0), (Waveform.LOOP_FORWARD, 0, 1),
    (Waveform.LOOP_BACKWARD, 1, 0), (Waveform.LOOP_FORWARD_BACKWARD, 0, 0)])
def test_zero_length_intervals_jump(waveform, before, after):
    op = TLoop(waveform=waveform, time_zero=5, forward_time=0, backward_time=0, forward_wait=0,
               backward_wait=0)
    assert alpha(op, 4.999) == before
    assert alpha(op, 5) == after and alpha(op, 1e6) == after
    assert alpha_array(op, np.array([4.999, 5, 1e6])).tolist() == [before, after, after]


def test_zero_forward_time_with_waits_in_a_loop():
    op = TLoop(waveform="loop_forward_backward", forward_time=0, forward_wait=1, backward_time=2,
               backward_wait=1)
    assert [alpha(op, t) for t in (0, 0.5, 1, 2, 3, 3.5, 4)] == [1, 1, 1, 0.5, 0, 0, 1]


def test_unused_times_do_not_matter():
    a = TLoop(waveform="loop_forward", forward_time=2, backward_time=99, backward_wait=99, forward_wait=0)
    assert [alpha(a, t) for t in (0, 1, 2, 3)] == [0, 0.5, 0, 0.5]
    b = TLoop(waveform="one_shot_backward", forward_time=99, forward_wait=99, backward_time=2)
    assert [alpha(b, t) for t in (0, 1, 2, 3)] == [1, 0.5, 0, 0]


durations = st.one_of(st.just(0.0), st.floats(1e-3, 10))  # a cycle far below the ulp of t is noise
timings = st.fixed_dictionaries({
    "time_zero": st.floats(-100, 100), "phase": st.floats(-10, 10),
    "forward_time": durations, "backward_time": durations,
    "forward_wait": durations, "backward_wait": durations,
    "waveform": st.sampled_from(list(Waveform))})


@settings(max_examples=300)
@given(timings, st.lists(st.floats(-200, 1e6), min_size=1, max_size=20))
def test_vectorized_alpha_equals_scalar(timing, ts):
    op = TLoop(**timing)
    expected = [alpha(op, t) for t in ts]
    assert alpha_array(op, np.array(ts)).tolist() == expected
    assert all(0.0 <= a <= 1.0 for a in expected)


def test_value_interpolation_and_jumps():
    p = PPath(points=[(0, 0, 0, 0), (0.5, 10, 0, 0), (0.5, 20, 0, 0), (1, 20, 10, 0)])
    assert value_at(p, -1) == (0, 0, 0) and value_at(p, 0) == (0, 0, 0)
    assert value_at(p, 0.25) == (5, 0, 0)
    assert value_at(p, 0.5) == (20, 0, 0)  # right-continuous at a repeated alpha
    assert value_at(p, 0.75) == (20, 5, 0)
    assert value_at(p, 1) == (20, 10, 0) == value_at(p, 2)
    assert value_at(Scaler(points=[(0, 1), (1, 3)]), 0.5) == 2
    assert value_at(Opacator(points=[(0, 0), (1, 1)]), 0.25) == 0.25
    assert value_at(Colorer(points=[(0, 0, 0, 0), (1, 1, 0.5, 0)]), 0.5) == (0.5, 0.25, 0)
    with pytest.raises(ValidationError):
        value_at(PPath(), 0.5)


def test_rotation_interpolation_is_normalized_and_short():
    q90 = quat.from_axis_angle((0, 1, 0), math.pi / 2)
    r = RPath(points=[(0, 0, 0, 0, 1), (1, *(-c for c in q90))])  # -q90: same rotation, long way round
    mid = value_at(r, 0.5)
    assert abs(quat.norm(mid) - 1) < 1e-12
    assert np.allclose(quat.to_matrix3(mid), quat.to_matrix3(quat.from_axis_angle((0, 1, 0), math.pi / 4)),
                       atol=1e-6)
    pr = PRPath(points=[(0, 1, 2, 3, 0, 0, 0, 1), (1, 3, 2, 1, *q90)])
    pos, rot = value_at(pr, 0.5)
    assert pos == (2, 2, 2) and abs(quat.norm(rot) - 1) < 1e-12


def test_operator_transforms_are_relative():
    p = PPath(points=[(0, 5, 5, 5), (1, 15, 5, 5)])
    assert operator_transform(p, 0).is_identity()  # alpha 0: no change (spec 7.4)
    assert operator_transform(p, 0.5).translation == (5, 0, 0)
    assert operator_transform(Scaler(points=[(0, 1), (1, 3)]), 1).scale == 3
    q = quat.from_axis_angle((0, 0, 1), 1.0)
    rot = operator_transform(RPath(points=[(0, 0, 0, 0, 1), (1, *q)]), 1).rotation
    assert np.allclose(rot, q, atol=1e-7)
    with pytest.raises(TypeError):
        operator_transform(Colorer(points=[(0, 1, 1, 1)]), 0)


def test_tloop_index():
    assert tloop_index(0.5, 1) is None            # nothing but the TLoop
    assert [tloop_index(a, 2) for a in (0, 0.5, 1)] == [1, 1, 1]
    assert [tloop_index(a, 3) for a in (0, 0.5, 0.51, 1)] == [1, 1, 2, 2]
    assert [tloop_index(a, 5) for a in (0, 0.16, 0.17, 0.5, 0.83, 0.84, 1)] == [1, 1, 2, 2, 3, 4, 4]
    assert tloop_index(1.5, 5) == 4 and tloop_index(-1, 5) == 1  # clamped


@settings(max_examples=200)
@given(st.floats(0, 1), st.integers(2, 50))
def test_tloop_index_stays_in_range(a, n):
    assert 1 <= tloop_index(a, n) <= n - 1


def test_movie_frame():
    assert movie_frame(0.3, 0) is None
    assert [movie_frame(a, 3) for a in (0, 0.25, 0.26, 0.75, 0.76, 1)] == [0, 0, 1, 1, 2, 2]


def test_lod_child():
    d = (1000.0, 100.0, 10.0)
    assert [lod_child(d, x) for x in (5000, 1000.0001, 1000, 500, 100, 50, 10, 5, 0)] == \
        [0, 0, 1, 1, 2, 2, 3, 3, 3]
    assert lod_child(d, 5, number_of_children=3) == 2  # clamped to the last child
    assert lod_child((), 5) == 0
    assert lod_child(LOD(distances=d).distances, 20) == 2


def test_pause_and_resume_continue_where_paused():
    op = TLoop(waveform="loop_forward", forward_time=2, forward_wait=0)
    paused_alpha = alpha(op, 0.5)
    op.time_zero = resumed_time_zero(op.time_zero, paused_at=0.5, resumed_at=10.0)
    assert alpha(op, 10.0) == paused_alpha == 0.25
    assert alpha(op, 10.5) == 0.5


positive = st.floats(1e-3, 10)
new_timings = st.fixed_dictionaries({}, optional={
    "forward_time": positive, "backward_time": positive, "forward_wait": positive, "backward_wait": positive})


@settings(max_examples=300)
@given(timings, st.floats(-50, 500), new_timings, st.booleans())
def test_continuous_speed_change_keeps_alpha(timing, t, new, change_all):
    """Whenever the new timing can show the current alpha at all (every segment it needs is
    longer than 0), alpha stays the same at the moment of the change."""
    if change_all:
        new = {k: new.get(k, 1.0) for k in ("forward_time", "backward_time", "forward_wait", "backward_wait")}
    else:
        timing = {**timing, **{k: v or 1.0 for k, v in timing.items() if k.endswith(("_time", "_wait"))
                               and k != "time_zero"}}
    op = TLoop(**timing)
    before = alpha(op, t)
    new_zero = continuous_time_zero(op, t, **new)
    changed = TLoop(**{**timing, **new, "time_zero": new_zero})
    assert alpha(changed, t) == pytest.approx(before, abs=1e-6)


def test_continuous_change_keeps_direction_and_speed_scales():
    op = TLoop(waveform="loop_forward_backward", forward_time=2, forward_wait=1, backward_time=2, backward_wait=1)
    t = 3.5  # falling: alpha 0.75
    assert alpha(op, t) == 0.75
    tz = continuous_time_zero(op, t, backward_time=4)
    slow = TLoop(waveform="loop_forward_backward", forward_time=2, forward_wait=1, backward_time=4,
                 backward_wait=1, time_zero=tz)
    assert alpha(slow, t) == 0.75 and alpha(slow, t + 1) == 0.5  # still falling, at half the speed
    # before the start nothing moves; after a one-shot it stays finished
    late = TLoop(waveform="one_shot_forward", time_zero=100, forward_time=1)
    assert continuous_time_zero(late, 50, forward_time=9) == 100
    done = TLoop(waveform="one_shot_forward", forward_time=1)
    tz = continuous_time_zero(done, 5, forward_time=9)
    assert alpha(TLoop(waveform="one_shot_forward", forward_time=9, time_zero=tz), 5) == 1
    with pytest.raises(TypeError):
        continuous_time_zero(op, 0, speed=2)


spline_ops = st.sampled_from(["PPath", "RPath", "PRPath", "Scaler", "Colorer", "Opacator"])


@settings(max_examples=200)
@given(spline_ops, st.lists(st.floats(0, 1), min_size=0, max_size=6), st.data())
def test_vectorized_values_equal_scalar(kind, inner, data):
    from hwtool.model import KINDS_BY_NAME, fields_of
    from hwtool.model.animation import value_array
    cls = KINDS_BY_NAME[kind]
    width = len(dict(fields_of(cls))["points"].layout) - 1
    knots = [0.0] + sorted(inner) + [1.0]
    rows = [(k, *data.draw(st.lists(st.floats(-2, 2), min_size=width, max_size=width))) for k in knots]
    op = cls(points=rows)
    alphas = data.draw(st.lists(st.floats(-0.5, 1.5), min_size=1, max_size=10))
    got = value_array(op, np.array(alphas))
    for a, row in zip(alphas, got):
        v = value_at(op, a)
        expected = np.concatenate([np.ravel(x) for x in v]) if kind == "PRPath" else np.ravel(v)
        assert np.allclose(np.ravel(row), expected, atol=1e-9), (a, row, expected)
