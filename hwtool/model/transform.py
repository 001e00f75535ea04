"""gen_ori, the Transform of every object (spec 4.2, 6.1.1, 10.3.7).

A `GenOri` is a translation (3 x f64), a rotation quaternion [qx qy qz qw]
(4 x f32) and a uniform scale (f64), applied scale first, then rotation, then
translation:  p' = translation + scale * R(rotation) p.

`GenOri` is an immutable value.  The rotation is rounded to float32 at
construction so binary round trips are exact; it is *not* normalized there
(what a file says is kept, and validation reports quaternions that are not
normalized).  Everything computed from it (`apply`, `to_matrix`, `compose`,
`inverse`) uses the quaternion normalized in float64.

Matrices are 4x4 float64 numpy arrays for column vectors: ``M @ [x, y, z, 1]``,
translation in ``M[:3, 3]``.  `from_matrix` refuses what a gen_ori cannot
represent -- shear, non-uniform scale, mirroring, projection, singular or
non-finite matrices -- with a `GenOriError` whose code says which, so
importers can catch it and bake the matrix into the geometry instead.
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import ValidationError
from . import quat
from .f32 import f32_tuple


class GenOriError(ValidationError):
    """A matrix that no gen_ori represents (codes ``HW-E-MATRIX-*``)."""

    default_code = "HW-E-MATRIX"


@dataclasses.dataclass(frozen=True, eq=True)
class GenOri:
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    scale: float = 1.0

    def __post_init__(self):
        t = self.translation
        if not (type(t) is tuple and len(t) == 3 and type(t[0]) is float and type(t[1]) is float
                and type(t[2]) is float):
            t = tuple(float(v) for v in t)
        if len(t) != 3:
            raise ValidationError(f"translation needs 3 values, got {len(t)}", code="HW-E-GENORI-ARITY")
        try:
            r = f32_tuple(self.rotation, 4)
        except ValueError:
            raise ValidationError(f"rotation needs 4 values [qx qy qz qw], got {len(tuple(self.rotation))}",
                                  code="HW-E-GENORI-ARITY") from None
        object.__setattr__(self, "translation", t)
        object.__setattr__(self, "rotation", r)
        if type(self.scale) is not float:
            object.__setattr__(self, "scale", float(self.scale))

    # --- construction helpers -------------------------------------------------
    @classmethod
    def from_axis_angle(cls, axis, angle: float, *, translation=(0.0, 0.0, 0.0),
                        scale: float = 1.0) -> "GenOri":
        """A rotation by `angle` radians about `axis`, plus optional translation and scale."""
        return cls(translation, quat.from_axis_angle(axis, angle), scale)

    def is_identity(self) -> bool:
        return (self.translation == (0.0, 0.0, 0.0) and self.scale == 1.0
                and quat.canonical_sign(self.rotation) == (0.0, 0.0, 0.0, 1.0))

    def normalized(self) -> "GenOri":
        """The same transform with its quaternion normalized (then rounded to float32)."""
        return GenOri(self.translation, quat.canonical_sign(quat.normalize(self.rotation)), self.scale)

    # --- algebra --------------------------------------------------------------
    def apply(self, point) -> tuple[float, float, float]:
        """Transform one point: translation + scale * R p."""
        x, y, z = quat.rotate(self.rotation, point)
        s = self.scale
        tx, ty, tz = self.translation
        return (tx + s * x, ty + s * y, tz + s * z)

    def apply_vector(self, vector) -> tuple[float, float, float]:
        """Transform a direction (no translation): scale * R v."""
        x, y, z = quat.rotate(self.rotation, vector)
        return (self.scale * x, self.scale * y, self.scale * z)

    def apply_points(self, points):
        """Transform an (N, 3) array of points (numpy), float64 result.

        Written as three broadcast multiply-adds rather than ``pts @ M.T``: a
        3-column matmul goes through BLAS threading, which under load was 5-30x
        slower than this on half a million points.
        """
        import numpy as np
        m = self.to_matrix()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = pts[:, 0:1] * m[:3, 0] + pts[:, 1:2] * m[:3, 1]
        out += pts[:, 2:3] * m[:3, 2]
        out += m[:3, 3]
        return out

    def compose(self, inner: "GenOri") -> "GenOri":
        """The transform doing `inner` first, then self: ``a.compose(b).apply(p) == a.apply(b.apply(p))``.

        For a parent and a child, ``parent.compose(child)`` maps the child's
        coordinates to the parent's parent.  The result's quaternion is
        normalized before it is rounded to float32.
        """
        rotation = quat.canonical_sign(quat.multiply(quat.normalize(self.rotation),
                                                     quat.normalize(inner.rotation)))
        return GenOri(self.apply(inner.translation), quat.normalize(rotation), self.scale * inner.scale)

    __matmul__ = compose

    def inverse(self) -> "GenOri":
        """The transform undoing self; raises for scale 0 (or non-finite)."""
        s = self.scale
        if s == 0.0 or not math.isfinite(s):
            raise GenOriError(f"a gen_ori with scale {s!r} has no inverse", code="HW-E-MATRIX-SINGULAR")
        inv_q = quat.conjugate(quat.normalize(self.rotation))
        x, y, z = quat.rotate(inv_q, self.translation)
        return GenOri((-x / s, -y / s, -z / s), inv_q, 1.0 / s)

    # --- matrices -------------------------------------------------------------
    def to_matrix(self):
        """4x4 float64 matrix (column vectors, translation in the last column)."""
        import numpy as np
        m = np.eye(4)
        m[:3, :3] = np.asarray(quat.to_matrix3(self.rotation)) * self.scale
        m[:3, 3] = self.translation
        return m

    @classmethod
    def from_matrix(cls, matrix, *, tolerance: float = 1e-6) -> "GenOri":
        """Decompose a 4x4 matrix (HSJMatToGenOri); refuses what a gen_ori cannot hold.

        `tolerance` is relative: the columns of the upper 3x3 must be
        perpendicular and of equal length within it (float32 matrices of
        importers need about 1e-6); the scale is their mean length.  Error codes: ``HW-E-MATRIX-SHAPE``,
        ``-NONFINITE``, ``-PROJECTIVE``, ``-SINGULAR``, ``-MIRROR``,
        ``-NONUNIFORM-SCALE``, ``-SHEAR``.
        """
        rows = _rows4(matrix)
        if not all(math.isfinite(v) for row in rows for v in row):
            raise GenOriError("matrix has non-finite entries", code="HW-E-MATRIX-NONFINITE")
        size = max(max(abs(v) for row in rows for v in row), 1e-300)
        if any(abs(v) > tolerance * size for v in rows[3][:3]) or abs(rows[3][3] - 1.0) > tolerance:
            raise GenOriError("matrix has a projective last row (not 0 0 0 1)", code="HW-E-MATRIX-PROJECTIVE")
        cols = [[rows[i][j] for i in range(3)] for j in range(3)]  # the axes images
        lengths = [math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) for c in cols]
        x, y, z = cols
        det = (x[0] * (y[1] * z[2] - y[2] * z[1]) - y[0] * (x[1] * z[2] - x[2] * z[1])
               + z[0] * (x[1] * y[2] - x[2] * y[1]))
        if abs(det) < 1e-300 or min(lengths) == 0.0:
            raise GenOriError("matrix is singular (scale 0)", code="HW-E-MATRIX-SINGULAR")
        if det < 0:
            raise GenOriError("matrix mirrors (negative determinant); a gen_ori scale is positive",
                              code="HW-E-MATRIX-MIRROR")
        for i, j in ((0, 1), (0, 2), (1, 2)):
            cosine = sum(a * b for a, b in zip(cols[i], cols[j])) / (lengths[i] * lengths[j])
            if abs(cosine) > tolerance * 10:
                raise GenOriError("matrix has shear (its axes are not perpendicular)", code="HW-E-MATRIX-SHEAR")
        if max(lengths) - min(lengths) > tolerance * 10 * max(lengths):
            raise GenOriError(f"matrix has non-uniform scale {tuple(lengths)}", code="HW-E-MATRIX-NONUNIFORM-SCALE")
        scale = (lengths[0] + lengths[1] + lengths[2]) / 3.0
        r = [[rows[i][j] / lengths[j] for j in range(3)] for i in range(3)]
        return cls((rows[0][3], rows[1][3], rows[2][3]), quat.from_matrix3(r), scale)


def _rows4(matrix) -> list[list[float]]:
    """A 4x4 matrix (numpy array or nested sequences) as four lists of Python floats."""
    try:
        rows = matrix.tolist() if hasattr(matrix, "tolist") else [list(r) for r in matrix]
        ok = len(rows) == 4 and all(len(r) == 4 for r in rows)
    except TypeError:
        ok = False
    if not ok:
        import numpy as np
        raise GenOriError(f"expected a 4x4 matrix, got shape {np.shape(matrix)}", code="HW-E-MATRIX-SHAPE")
    try:
        return [[float(v) for v in r] for r in rows]
    except (TypeError, ValueError):
        raise GenOriError("matrix entries are not numbers", code="HW-E-MATRIX-SHAPE") from None

IDENTITY = GenOri()
