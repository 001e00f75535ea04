"""Quaternion arithmetic on [qx qy qz qw] tuples (spec 4.2, 10.3.7).

HoloWeb rotations are normalized quaternions [qx qy qz qw] rotating by
2*acos(qw) about [qx qy qz] (the spec's "cos^-1(qw)" is the half angle).
All functions here work in float64 and return normalized quaternions, as the
spec's built-in quaternion routines do (HSJQuatNorm, HSJQuatInterp).
Rounding to float32 for storage is the caller's business (`GenOri` does it).
"""

from __future__ import annotations

import math

Quat = tuple[float, float, float, float]
IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)


def norm(q) -> float:
    return math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def normalize(q) -> Quat:
    """q / |q|; the zero quaternion (no rotation information) becomes the identity."""
    n = norm(q)
    if n == 0.0 or not math.isfinite(n):
        return IDENTITY
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def multiply(a, b) -> Quat:
    """Hamilton product a*b: rotating by b first, then by a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def conjugate(q) -> Quat:
    """The inverse rotation of a normalized quaternion (HSJQuatInv)."""
    return (-q[0], -q[1], -q[2], q[3])


def from_axis_angle(axis, angle: float) -> Quat:
    """Rotation by `angle` radians about `axis` (any length but zero)."""
    x, y, z = (float(v) for v in axis)
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return IDENTITY
    s = math.sin(angle / 2.0) / n
    return normalize((x * s, y * s, z * s, math.cos(angle / 2.0)))


def to_matrix3(q) -> list[list[float]]:
    """Row-major 3x3 rotation matrix of q (normalized first)."""
    x, y, z, w = normalize(q)
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def from_matrix3(m) -> Quat:
    """Quaternion of a proper rotation matrix (Shepperd's method), with qw >= 0.

    The sign is fixed (qw >= 0, and for qw == 0 the first non-zero of x, y, z
    positive) so that the same matrix always gives the same bytes.
    """
    m00, m01, m02 = (float(v) for v in m[0])
    m10, m11, m12 = (float(v) for v in m[1])
    m20, m21, m22 = (float(v) for v in m[2])
    trace = m00 + m11 + m22
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    return canonical_sign(normalize(q))


def canonical_sign(q) -> Quat:
    """q or -q (the same rotation), whichever has qw > 0 (ties: first non-zero of x, y, z > 0)."""
    for c in (q[3], q[0], q[1], q[2]):
        if c != 0.0:
            return tuple(q) if c > 0 else (-q[0], -q[1], -q[2], -q[3])
    return tuple(q)


def rotate(q, p) -> tuple[float, float, float]:
    """Point or vector p rotated by q (normalized first)."""
    m = to_matrix3(q)
    x, y, z = p
    return (m[0][0] * x + m[0][1] * y + m[0][2] * z,
            m[1][0] * x + m[1][1] * y + m[1][2] * z,
            m[2][0] * x + m[2][1] * y + m[2][2] * z)


def interpolate(a, b, t: float) -> Quat:
    """Spherical linear interpolation along the shorter arc, normalized (spec 7.1.1, HSJQuatInterp).

    The spec leaves orientation interpolation to the browser; hwtool uses slerp
    (constant angular velocity between control points, and what glTF's LINEAR
    rotation channels mean, so exported animations move exactly as previewed).
    b is negated when a.b < 0 (a and -a are the same rotation), so the path is
    the short way round; nearly parallel inputs fall back to normalized lerp.
    t = 0 gives normalize(a), t = 1 gives normalize(+-b).
    """
    a = normalize(a)
    b = normalize(b)
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if dot < 0.0:
        b = (-b[0], -b[1], -b[2], -b[3])
        dot = -dot
    if dot > 0.9995:
        u, v = 1.0 - t, t
    else:
        theta = math.acos(min(dot, 1.0))
        sin_theta = math.sin(theta)
        u = math.sin((1.0 - t) * theta) / sin_theta
        v = math.sin(t * theta) / sin_theta
    return normalize((a[0] * u + b[0] * v, a[1] * u + b[1] * v,
                      a[2] * u + b[2] * v, a[3] * u + b[3] * v))
