"""Transform math of scene building (spec 4.1-4.2): unit and axis conversion, the split of
a matrix into a gen_ori and a residual that is baked into geometry, and the batched
TRS <-> matrix <-> quaternion conversions the animation tracks need.

Kept apart from `scenebuild` (which re-exports these names for the importers) because
it is pure numpy on matrices, with no knowledge of source or HoloWeb nodes beyond
`bake_linear`'s primitive.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .scenebuild_source import SourcePrimitive

RESIDUAL_TOLERANCE = 1e-6  # |residual - I| below this counts as a plain gen_ori
_EYE3 = np.eye(3)


def conversion_matrix(meters_per_unit: float = 1.0, up_axis: str = "Y") -> np.ndarray:
    """The 4x4 matrix taking source coordinates to vworld centimetres, +Y up (spec 4.1)."""
    c = np.eye(4) * (100.0 * float(meters_per_unit))
    c[3, 3] = 1.0
    if up_axis.upper() == "Z":  # (x, y, z) -> (x, z, -y)
        turn = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])
        c = turn @ c
    return c


@dataclasses.dataclass(frozen=True)
class SplitTransform:
    """A matrix as gen_ori parts plus the residual that a gen_ori cannot hold."""

    translation: np.ndarray   # (3,)
    rotation: np.ndarray      # (3, 3) proper rotation
    scale: float              # uniform, > 0
    residual: np.ndarray      # (3, 3); identity when the matrix was a similarity

    @property
    def has_residual(self) -> bool:
        return float(np.abs(self.residual - _EYE3).max()) > RESIDUAL_TOLERANCE

    def residual_kinds(self) -> list[str]:
        """Which of 'negative', 'nonuniform', 'shear' the residual contains."""
        kinds = []
        q = self.residual
        if np.linalg.det(q) < 0:
            kinds.append("negative")
        sym = 0.5 * (q + q.T)
        eig = np.abs(np.linalg.eigvalsh(sym))
        if np.ptp(eig) > 1e-6 * max(eig.max(), 1e-300):
            offdiag = np.abs(q - np.diag(np.diag(q))).max()
            kinds.append("shear" if offdiag > 1e-6 * np.abs(q).max() else "nonuniform")
        return kinds


def span_length(lo, hi) -> float:
    """|hi - lo|, without overflow in the squares (inf only when the length itself is)."""
    with np.errstate(over="ignore", invalid="ignore"):
        span = np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)
        largest = float(np.abs(span).max())
        if not 0 < largest < np.inf:
            return largest
        return largest * float(np.linalg.norm(span / largest))


def split_matrix(matrix: np.ndarray) -> SplitTransform:
    """Factor ``matrix = T @ R @ (s * residual)`` by polar decomposition (spec 4.2).

    The linear part A = R P with R a proper rotation and P symmetric (SVD);
    s = |det A|^(1/3); residual = P / s has |det| 1 and is the identity exactly
    when A is a rotation times a uniform positive scale.  A mirror (det < 0)
    leaves a residual with det -1.
    """
    m = np.asarray(matrix, dtype=np.float64)
    a = m[:3, :3]
    unit = float(np.abs(a).max())
    unit = unit if 0 < unit < np.inf else 1.0
    a = a / unit  # factored at unit size, so the products below cannot overflow
    r, s, residual = split_linear_parts(a[None])
    return SplitTransform(m[:3, 3].copy(), r[0], float(s[0]) * unit, residual[0])


def bake_linear(prim: SourcePrimitive, linear: np.ndarray) -> SourcePrimitive:
    """`prim` with positions multiplied by the 3x3 `linear`; normals by its inverse
    transpose (renormalized); triangle winding flipped when `linear` mirrors."""
    linear = np.asarray(linear, dtype=np.float64)
    k = linear[0, 0]
    if k > 0 and np.array_equal(linear, k * _EYE3):  # a uniform scale: normals stay as they are
        return dataclasses.replace(prim, positions=np.asarray(prim.positions, dtype=np.float64) * k)
    positions = np.asarray(prim.positions, dtype=np.float64) @ linear.T
    normals = prim.normals
    if normals is not None:
        inv_t = np.linalg.inv(linear).T
        with np.errstate(over="ignore", invalid="ignore"):  # an extreme matrix: the encoder refuses
            normals = np.asarray(normals, dtype=np.float64) @ inv_t.T  # what is not finite
            big = np.abs(normals).max(axis=1, keepdims=True)
            normals = normals / np.where(big > 0, big, 1.0)  # so the length cannot overflow
            length = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = normals / np.where(length > 0, length, 1.0)
    triangles = prim.triangles
    if triangles is not None and np.linalg.det(linear) < 0:
        triangles = np.asarray(triangles)[:, [0, 2, 1]]
    return dataclasses.replace(prim, positions=positions, normals=normals, triangles=triangles)


def trs_matrices(translation: np.ndarray, rotation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(K, 4, 4) matrices T @ R @ S from (K, 3) translations, (K, 4) xyzw quaternions, (K, 3) scales."""
    q = np.asarray(rotation, dtype=np.float64)
    q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-300)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    rot = np.empty((len(q), 3, 3))
    rot[:, 0, 0] = 1 - 2 * (y * y + z * z)
    rot[:, 0, 1] = 2 * (x * y - z * w)
    rot[:, 0, 2] = 2 * (x * z + y * w)
    rot[:, 1, 0] = 2 * (x * y + z * w)
    rot[:, 1, 1] = 1 - 2 * (x * x + z * z)
    rot[:, 1, 2] = 2 * (y * z - x * w)
    rot[:, 2, 0] = 2 * (x * z - y * w)
    rot[:, 2, 1] = 2 * (y * z + x * w)
    rot[:, 2, 2] = 1 - 2 * (x * x + y * y)
    out = np.zeros((len(q), 4, 4))
    out[:, :3, :3] = rot * np.asarray(scale, dtype=np.float64)[:, None, :]
    out[:, :3, 3] = translation
    out[:, 3, 3] = 1.0
    return out


def matrix_to_trs(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(translation, xyzw quaternion, per-axis scale) of a T @ R @ S matrix (negative det on x)."""
    m = np.asarray(matrix, dtype=np.float64)
    a = m[:3, :3]
    scale = np.linalg.norm(a, axis=0)
    if np.linalg.det(a) < 0:
        scale[0] = -scale[0]
    rot = a / np.where(scale != 0, scale, 1.0)
    return m[:3, 3].copy(), rotation_to_quat(rot), scale


def rotation_to_quat(r: np.ndarray) -> np.ndarray:
    """xyzw quaternion of a proper rotation matrix (Shepperd's method)."""
    return rotations_to_quats(np.asarray(r, dtype=np.float64)[None])[0]


def rotations_to_quats(r: np.ndarray) -> np.ndarray:
    """(K, 4) xyzw quaternions of (K, 3, 3) proper rotations (Shepperd's method, vectorized)."""
    m = np.asarray(r, dtype=np.float64)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    candidates = np.stack([
        np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1],
                  1 + m00 + m11 + m22], 1),
        np.stack([1 + m00 - m11 - m22, m[:, 0, 1] + m[:, 1, 0], m[:, 0, 2] + m[:, 2, 0],
                  m[:, 2, 1] - m[:, 1, 2]], 1),
        np.stack([m[:, 0, 1] + m[:, 1, 0], 1 + m11 - m00 - m22, m[:, 1, 2] + m[:, 2, 1],
                  m[:, 0, 2] - m[:, 2, 0]], 1),
        np.stack([m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1], 1 + m22 - m00 - m11,
                  m[:, 1, 0] - m[:, 0, 1]], 1)], 1)  # (K, 4 cases, 4)
    best = np.argmax(np.stack([m00 + m11 + m22, m00, m11, m22], 1), axis=1)
    q = candidates[np.arange(len(m)), best]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.where((q[:, 3] < 0)[:, None], -q, q)


def split_linear_parts(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Polar split of (K, 3, 3) linear parts: (rotations, uniform scales, residuals), as `split_matrix`.

    When every part is a similarity (a rotation and uniform scale: most matrices, and most
    animated tracks) the split is read off directly, without the SVD (~1 ms a track)."""
    a = np.asarray(a, dtype=np.float64)
    if len(a):
        with np.errstate(all="ignore"):  # huge or denormal parts: not similar, so the SVD below
            gram = np.transpose(a, (0, 2, 1)) @ a
            s2 = gram[:, 0, 0]
            det = np.linalg.det(a)
            similar = (det > 0).all() and (np.abs(gram - s2[:, None, None] * _EYE3).max(axis=(1, 2))
                                           <= 1e-12 * s2).all()
        if similar:
            s = np.cbrt(det)
            return a / s[:, None, None], s, np.repeat(_EYE3[None], len(a), axis=0)
    u, sv, vt = np.linalg.svd(a)
    flip = np.linalg.det(u @ vt) < 0
    u[flip, :, -1] *= -1
    sv[flip, -1] *= -1
    r = u @ vt
    p = np.transpose(vt, (0, 2, 1)) @ (sv[:, :, None] * vt)
    det = np.abs(np.prod(sv, axis=1))
    s = np.where(det > 0, np.cbrt(det), 0.0)
    residual = np.where((s > 0)[:, None, None], p / np.where(s > 0, s, 1.0)[:, None, None], np.eye(3))
    return r, s, residual
