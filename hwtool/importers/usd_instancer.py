"""Where a PointInstancer puts its instances, how they move, what they are called (spec 4.2,
7.4-7.7, 9.1).

usd-core's `ComputeInstanceTransformsAtTime` gives each instance's matrix
(scale, then orientation, then position; velocities applied), but builds the
rotation from the quaternion *as stored* (GfMatrix4d::SetRotate does not
normalize).  Orientations are usually half-precision (``quath[]``), whose
rounding leaves |q|^2 off 1 by up to ~1e-3, so the matrix came out as a
rotation times a slightly non-uniform scale: every instance warned of a baked
non-uniform scale and, each with its own residual, shared no geometry.
`instance_matrices` puts the unit rotation back (exactly: usd-core's matrix
is (1 - |q|^2) I + |q|^2 R(q/|q|)).

An instancer whose positions, orientations or scales (or velocities) have time
samples moves its instances: `sample_times` says when to sample them (every
authored sample and every time code between, at most MAX_SAMPLES) and
`matrix_tracks` turns each instance's sampled matrices into translation,
rotation and scale tracks, which scenebuild reduces to PRPath/PPath/RPath and
Scaler operators as for any animated node.  `instance_names` reads the names
hwtool's USD export keeps in ``customData["holoweb:instanceNames"]``.
"""

from __future__ import annotations

import math

import numpy as np

from .scenebuild import rotations_to_quats, trs_matrices
from .scenebuild_tracks import Track, align_quaternions
from .usd_stage import attr_value

MAX_SAMPLES = 4000          # time samples per animated prim (as for xformOps)
MAX_MATRICES = 1_000_000    # sampled instance matrices per instancer


def instance_matrices(pi, time) -> list[np.ndarray]:
    """Each instance's local matrix (column vectors; the prototype root's own transform excluded,
    the mask ignored, so the list stays aligned with protoIndices) at `time`, rotations unit."""
    from pxr import UsdGeom

    xforms = pi.ComputeInstanceTransformsAtTime(time, time, UsdGeom.PointInstancer.ExcludeProtoXform,
                                                UsdGeom.PointInstancer.IgnoreMask)
    if not xforms:
        return []
    rows = np.array([np.array(m, dtype=np.float64) for m in xforms]).reshape(-1, 4, 4)
    quats = _orientations(pi, time, len(rows))
    if quats is not None:
        rows[:, :3, :3] = _unit_rotations(rows[:, :3, :3], quats)
    return list(np.transpose(rows, (0, 2, 1)))


def _orientations(pi, time, count: int) -> np.ndarray | None:
    """(count, 4) xyzw quaternions usd-core used at `time` (orientationsf when authored, as it
    prefers), or None when they cannot be known: none, a length that does not match, or angular
    velocities (usd-core then turns each one on from its sample)."""
    if pi.GetAngularVelocitiesAttr().HasAuthoredValue():
        return None
    attr = pi.GetOrientationsAttr()
    if hasattr(pi, "GetOrientationsfAttr") and pi.GetOrientationsfAttr().HasAuthoredValue():
        attr = pi.GetOrientationsfAttr()
    value = attr_value(attr, time)
    if value is None or len(value) != count:
        return None
    try:   # Gf quaternions lie in memory as (x, y, z, w), imaginary part first
        quats = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return quats if quats.shape == (count, 4) else None


def _unit_rotations(linear: np.ndarray, quats: np.ndarray) -> np.ndarray:
    """(K, 3, 3) row-vector linear parts S R'(q) with R'(q) = (1 - |q|^2) I + |q|^2 R(q/|q|), as
    usd-core builds them, turned into S R(q/|q|)."""
    norm2 = np.einsum("ij,ij->i", quats, quats)
    ok = np.isfinite(norm2) & (norm2 > 1e-12) & np.all(np.isfinite(linear), axis=(1, 2))
    if not ok.any():
        return linear
    unit = quats[ok] / np.sqrt(norm2[ok])[:, None]
    k = len(unit)
    rot = np.transpose(trs_matrices(np.zeros((k, 3)), unit, np.ones((k, 3)))[:, :3, :3], (0, 2, 1))  # row form
    stored = (1.0 - norm2[ok])[:, None, None] * np.eye(3)[None] + norm2[ok][:, None, None] * rot
    out = linear.copy()
    out[ok] = linear[ok] @ np.linalg.solve(stored, rot)
    return out


def sample_times(pi) -> np.ndarray:
    """Time codes at which to sample an animated instancer: every authored sample of what places or
    picks its instances and every time code in between; empty when nothing animates."""
    attrs = [pi.GetPositionsAttr(), pi.GetOrientationsAttr(), pi.GetScalesAttr(), pi.GetVelocitiesAttr(),
             pi.GetAccelerationsAttr(), pi.GetAngularVelocitiesAttr(), pi.GetProtoIndicesAttr(),
             pi.GetInvisibleIdsAttr()]
    if hasattr(pi, "GetOrientationsfAttr"):
        attrs.append(pi.GetOrientationsfAttr())
    samples: set[float] = set()
    for attr in attrs:
        samples.update(float(t) for t in attr.GetTimeSamples())
    if len(samples) < 2:
        return np.zeros(0)
    lo, hi = min(samples), max(samples)
    grid = set(samples)
    if hi - lo <= MAX_SAMPLES:
        grid.update(float(t) for t in range(math.ceil(lo), math.floor(hi) + 1))
    times = np.array(sorted(grid), dtype=np.float64)
    return np.linspace(lo, hi, MAX_SAMPLES) if len(times) > MAX_SAMPLES else times


def matrix_tracks(times: np.ndarray, matrices: np.ndarray) -> list[Track]:
    """LINEAR translation/rotation/scale tracks of a local matrix sampled at `times` ((K, 4, 4),
    column vectors; T @ R @ S with a mirror on x), only for the parts that change."""
    m = np.asarray(matrices, dtype=np.float64)
    a = m[:, :3, :3]
    trans = m[:, :3, 3].copy()
    scales = np.linalg.norm(a, axis=1)
    scales[np.linalg.det(a) < 0, 0] *= -1.0
    rots = a / np.where(scales != 0, scales, 1.0)[:, None, :]
    quats = align_quaternions(rotations_to_quats(rots))
    tracks = []
    for path, values in (("translation", trans), ("rotation", quats), ("scale", scales)):
        if np.ptp(values, axis=0).max() > 1e-9 * max(1.0, np.abs(values).max()):
            tracks.append(Track(path, np.asarray(times, dtype=np.float64).copy(), values, "LINEAR"))
    return tracks


def instance_names(prim) -> list[str]:
    """Per-instance names hwtool's USD export keeps in the instancer's customData ("": unnamed)."""
    names = prim.GetCustomDataByKey("holoweb:instanceNames")
    if names is None or isinstance(names, (str, bytes, dict)):
        return []
    try:
        names = list(names)
    except TypeError:
        return []
    return names if all(isinstance(n, str) for n in names) else []
