"""gen_ori (spec 4.2) and quaternions (10.3.7): algebra, matrices, refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hwtool.model import GenOri, GenOriError
from hwtool.model import quat

finite = st.floats(-1e3, 1e3, allow_nan=False)
unit_quats = st.tuples(finite, finite, finite, finite).filter(lambda q: quat.norm(q) > 1e-3).map(quat.normalize)
gen_oris = st.builds(GenOri, st.tuples(finite, finite, finite), unit_quats,
                     st.floats(1e-2, 1e2))


def close(a, b, tol=1e-9):
    return np.allclose(np.asarray(a, float), np.asarray(b, float), atol=tol, rtol=tol)


def test_order_is_scale_then_rotation_then_translation():
    g = GenOri(translation=(10, 0, 0), rotation=quat.from_axis_angle((0, 0, 1), math.pi / 2), scale=2)
    assert close(g.apply((1, 0, 0)), (10, 2, 0), 1e-6)
    assert close(g.apply_vector((1, 0, 0)), (0, 2, 0), 1e-6)
    assert close(g.to_matrix() @ [1, 0, 0, 1], [10, 2, 0, 1], 1e-6)


@settings(max_examples=200)
@given(gen_oris, gen_oris, st.tuples(finite, finite, finite))
def test_compose_applies_inner_first(a, b, p):
    # the composed quaternion is rounded to float32 (spec 4.2), an error of a few
    # 1e-8 radians: allow it at the size of the point it rotates
    tol = 1e-4 + 1e-7 * a.scale * float(np.linalg.norm(b.apply(p)))
    assert np.allclose(a.compose(b).apply(p), a.apply(b.apply(p)), atol=tol, rtol=1e-4)
    product = a.to_matrix() @ b.to_matrix()
    assert np.allclose((a @ b).to_matrix(), product, rtol=1e-4,
                       atol=1e-4 + 1e-6 * float(np.abs(product).max()))


@settings(max_examples=200)
@given(gen_oris, st.tuples(finite, finite, finite))
def test_inverse_undoes(g, p):
    # undoing divides by the scale: float32 quaternion rounding grows with |g(p)| / scale
    reach = float(np.linalg.norm(g.apply(p))) / g.scale + float(np.linalg.norm(g.translation)) / g.scale
    assert np.allclose(g.inverse().apply(g.apply(p)), p, rtol=1e-4, atol=1e-4 + 1e-6 * reach)
    assert np.allclose(g.compose(g.inverse()).to_matrix(), np.eye(4), rtol=1e-5,
                       atol=1e-5 + 1e-6 * float(np.linalg.norm(g.translation)))


@settings(max_examples=200)
@given(gen_oris)
def test_matrix_round_trip(g):
    back = GenOri.from_matrix(g.to_matrix())
    assert close(back.to_matrix(), g.to_matrix(), 1e-5)
    assert back.rotation[3] >= 0  # canonical sign
    assert GenOri.from_matrix(g.to_matrix()) == back  # the same matrix always decomposes the same


@pytest.mark.parametrize("scale", [2.0, 0.5, 1e-6, 1e6])
def test_axis_aligned_scale_comes_back_exactly(scale):
    assert GenOri.from_matrix(np.diag([scale, scale, scale, 1.0])) == GenOri(scale=scale)


def test_rotation_is_float32_but_not_normalized_silently():
    g = GenOri(rotation=(0, 0, 0, 2))
    assert g.rotation == (0.0, 0.0, 0.0, 2.0)
    assert g.normalized().rotation == (0.0, 0.0, 0.0, 1.0)
    assert close(g.apply((1, 2, 3)), (1, 2, 3))  # applied normalized
    assert GenOri(rotation=(-0.0, 0, 0, -1)).is_identity()


@pytest.mark.parametrize("matrix,code", [
    (np.diag([1.0, 2.0, 1.0, 1.0]), "HW-E-MATRIX-NONUNIFORM-SCALE"),
    (np.array([[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]), "HW-E-MATRIX-SHEAR"),
    (np.diag([-1.0, 1.0, 1.0, 1.0]), "HW-E-MATRIX-MIRROR"),
    (np.diag([0.0, 0.0, 0.0, 1.0]), "HW-E-MATRIX-SINGULAR"),
    (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.1, 1.0]]), "HW-E-MATRIX-PROJECTIVE"),
    (np.full((4, 4), np.nan), "HW-E-MATRIX-NONFINITE"),
    (np.eye(3), "HW-E-MATRIX-SHAPE"),
])
def test_unrepresentable_matrices_are_refused_with_a_code(matrix, code):
    with pytest.raises(GenOriError) as info:
        GenOri.from_matrix(matrix)
    assert info.value.code == code
    assert info.value.exit_code == 1


def test_float32_matrix_noise_is_tolerated():
    g = GenOri((1, 2, 3), quat.from_axis_angle((1, 1, 0), 0.7), 3.5)
    noisy = g.to_matrix().astype(np.float32).astype(np.float64)
    assert close(GenOri.from_matrix(noisy).to_matrix(), g.to_matrix(), 1e-5)


def test_inverse_of_zero_scale_is_refused():
    with pytest.raises(GenOriError):
        GenOri(scale=0).inverse()


def test_apply_points_matches_apply():
    g = GenOri((1, 2, 3), quat.from_axis_angle((0, 1, 0), 1.0), 2.0)
    pts = np.array([[0, 0, 0], [1, 2, 3], [-4, 5, 0.5]])
    assert close(g.apply_points(pts), [g.apply(p) for p in pts])


@settings(max_examples=200)
@given(unit_quats, unit_quats, st.floats(0, 1))
def test_slerp_normalized_and_shortest(a, b, t):
    q = quat.interpolate(a, b, t)
    assert abs(quat.norm(q) - 1) < 1e-12
    nb = tuple(-x for x in b)
    assert close(quat.interpolate(a, nb, t), q, 1e-9)  # -b is the same rotation: same path
    # the angle travelled never exceeds the short arc
    dot = abs(sum(x * y for x, y in zip(a, b)))
    short = 2 * math.acos(min(1.0, dot))
    travelled = 2 * math.acos(min(1.0, abs(sum(x * y for x, y in zip(a, q)))))
    assert travelled <= short + 1e-6


def test_slerp_endpoints_and_constant_speed():
    a, b = quat.IDENTITY, quat.from_axis_angle((0, 0, 1), 2.0)
    assert close(quat.interpolate(a, b, 0), a) and close(quat.interpolate(a, b, 1), b)
    mid = quat.interpolate(a, b, 0.25)
    assert close(mid, quat.from_axis_angle((0, 0, 1), 0.5))


def test_matrix_to_quaternion_all_branches():
    for axis in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)]:
        for angle in [0.1, 3.0, math.pi, -2.5]:
            q = quat.from_axis_angle(axis, angle)
            back = quat.from_matrix3(quat.to_matrix3(q))
            assert close(quat.to_matrix3(back), quat.to_matrix3(q))
            assert back == quat.canonical_sign(back)
