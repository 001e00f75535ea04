"""Elemental animation semantics as pure functions of time (spec 7.1-7.13, 10.3.3).

time -> alpha (`alpha`, `alpha_array`): the six sequencing waveforms of 7.1.2
from the six timing values of 7.1.3.  With ``tau = t - (time_zero + phase)``:

- every interval is half-open, ``[start, end)``, so at a boundary the next
  segment's value holds (a loop without wait is back at 0 exactly at tau = F);
- before the start (tau < 0) alpha holds its starting value: 0 for the forward
  and forward+backward waveforms, 1 for the backward ones -- loops included
  (hwtool's reading: the start time is when the operator starts);
- one-shots hold their final value after they end (1 forward, 0 otherwise);
- loops repeat with period F+Wf (forward), B+Wb (backward) or F+Wf+B+Wb;
  a loop whose period is 0 holds its one-shot final value;
- a zero forward/backward time is an instantaneous jump; negative times count
  as 0 (validation reports them).

alpha -> value (`value_at`, vectorized `value_array`): the first-order
non-uniform spline of 7.1.1.  alpha at or below the first control alpha gives the first value, at or above
the last gives the last; between, linear interpolation of the bracketing pair,
right-continuous where two control points share an alpha (a jump).
Quaternions are interpolated by shortest-path slerp and normalized.

What a value does to the group (`operator_transform`): the group's effective
transform is ``group.transform.compose(operator_transform(op, alpha))``:
PPath offsets by P(alpha) - P(0) (7.4: alpha 0 causes no change), RPath
rotates by q(alpha), PRPath both, Scaler multiplies the scale by s(alpha).

Switches: `tloop_index` (7.10), `movie_frame` (7.11), `lod_child` (7.13).
Java control (10.3.3): `resumed_time_zero` (HSJPauseAni) and
`continuous_time_zero` (HSJSetAniFBT / HSJSetAniFBW with continuous = 1).
"""

from __future__ import annotations

import bisect
import math
from typing import Any

from ..errors import ValidationError
from . import quat
from .enums import Waveform
from .transform import GenOri

# --- time -> alpha --------------------------------------------------------------


def _durations(op: Any) -> tuple[float, float, float, float]:
    return (max(op.forward_time, 0.0), max(op.forward_wait, 0.0),
            max(op.backward_time, 0.0), max(op.backward_wait, 0.0))


def _segments(waveform: Waveform, f: float, wf: float, b: float, wb: float):
    """The cycle as (duration, alpha_from, alpha_to) segments, and whether it repeats."""
    w = Waveform(waveform)
    if w is Waveform.ONE_SHOT_FORWARD:
        return ((f, 0.0, 1.0),), False
    if w is Waveform.ONE_SHOT_BACKWARD:
        return ((b, 1.0, 0.0),), False
    if w is Waveform.ONE_SHOT_FORWARD_BACKWARD:
        return ((f, 0.0, 1.0), (wf, 1.0, 1.0), (b, 1.0, 0.0)), False
    if w is Waveform.LOOP_FORWARD:
        return ((f, 0.0, 1.0), (wf, 1.0, 1.0)), True
    if w is Waveform.LOOP_BACKWARD:
        return ((b, 1.0, 0.0), (wb, 0.0, 0.0)), True
    return ((f, 0.0, 1.0), (wf, 1.0, 1.0), (b, 1.0, 0.0), (wb, 0.0, 0.0)), True


def _final(waveform: Waveform) -> float:
    return 1.0 if Waveform(waveform) in (Waveform.ONE_SHOT_FORWARD, Waveform.LOOP_FORWARD) else 0.0


def _initial(waveform: Waveform) -> float:
    return 1.0 if Waveform(waveform).backward and not Waveform(waveform).forward else 0.0


def _cycle_position(op: Any, t: float):
    """Where t falls: ("before" | "after" | segment index, fraction of that segment, the segments)."""
    segments, looping = _segments(op.waveform, *_durations(op))
    tau = t - (op.time_zero + op.phase)
    if tau < 0.0:
        return "before", 0.0, segments
    period = sum(d for d, _, _ in segments)
    if looping:
        if period <= 0.0:
            return "after", 1.0, segments
        tau = math.fmod(tau, period)
    elif tau >= period:
        return "after", 1.0, segments
    start = 0.0
    for i, (d, _, _) in enumerate(segments):
        if start <= tau < start + d:
            return i, (tau - start) / d, segments
        start += d
    return "after", 1.0, segments  # rounding at the very end of a cycle


def alpha(op: Any, t: float) -> float:
    """alpha in [0, 1] of elemental operator `op` at vworld time `t` (spec 7.1.2-7.1.4)."""
    where, frac, segments = _cycle_position(op, float(t))
    if where == "before":
        return _initial(op.waveform)
    if where == "after":
        return _final(op.waveform)
    _, a0, a1 = segments[where]
    return a0 + (a1 - a0) * frac


def alpha_array(op: Any, t):
    """`alpha` for a numpy array of times (same semantics, vectorized)."""
    import numpy as np
    t = np.asarray(t, dtype=np.float64)
    segments, looping = _segments(op.waveform, *_durations(op))
    tau = t - (op.time_zero + op.phase)
    period = sum(d for d, _, _ in segments)
    out = np.full(t.shape, _final(op.waveform))
    if looping and period > 0.0:
        pos = np.fmod(np.maximum(tau, 0.0), period)
        active = np.ones(t.shape, dtype=bool)
    else:
        pos = tau
        active = (tau >= 0.0) & (tau < period)
    start = 0.0
    for d, a0, a1 in segments:
        inside = active & (pos >= start) & (pos < start + d)
        if d > 0.0:
            out = np.where(inside, a0 + (a1 - a0) * (pos - start) / d, out)
        start += d
    return np.where(tau < 0.0, _initial(op.waveform), out)


# --- alpha -> value -------------------------------------------------------------


def _bracket(alphas: list[float], a: float) -> tuple[int, float]:
    """Segment index i and weight w so the value is v[i]*(1-w) + v[i+1]*w (7.1.1)."""
    n = len(alphas)
    if n == 1 or a <= alphas[0]:
        return 0, 0.0
    if a >= alphas[-1]:
        return n - 1, 0.0
    i = bisect.bisect_right(alphas, a) - 1
    span = alphas[i + 1] - alphas[i]
    return i, (a - alphas[i]) / span if span > 0.0 else 0.0


def _lerp(p, q, w: float) -> tuple[float, ...]:
    return tuple(x * (1.0 - w) + y * w for x, y in zip(p, q))


def interpolate_records(points, a: float, quaternion_columns: slice | None = None) -> tuple[float, ...]:
    """The interpolated value columns (everything after alpha) of a control array at alpha `a`.

    Columns in `quaternion_columns` (indices into the value columns) are
    slerped and normalized instead of lerped.
    """
    if not points:
        raise ValidationError("an elemental operator without control points has no value",
                              code="HW-E-ALPHA-EMPTY")
    alphas = [p[0] for p in points]
    i, w = _bracket(alphas, a)
    v0 = points[i][1:]
    if w == 0.0:
        v = tuple(v0)
        if quaternion_columns is not None:
            v = v[:quaternion_columns.start] + quat.normalize(v[quaternion_columns]) + v[quaternion_columns.stop:]
        return v
    v1 = points[i + 1][1:]
    if quaternion_columns is None:
        return _lerp(v0, v1, w)
    qs = quaternion_columns
    return (_lerp(v0[:qs.start], v1[:qs.start], w) + quat.interpolate(v0[qs], v1[qs], w)
            + _lerp(v0[qs.stop:], v1[qs.stop:], w))


def value_at(op: Any, a: float):
    """The control value of spline operator `op` at alpha `a` (spec 7.1.1, 7.4-7.9).

    PPath -> (x, y, z); RPath -> normalized (qx, qy, qz, qw); PRPath ->
    ((x, y, z), (qx, qy, qz, qw)); Scaler -> scale; Colorer -> (r, g, b);
    Opacator -> opacity.  Switch operators use `tloop_index` / `lod_child`.
    """
    kind = op.KIND
    if kind == "PPath" or kind == "Colorer":
        return interpolate_records(op.points, a)
    if kind == "RPath":
        return interpolate_records(op.points, a, slice(0, 4))
    if kind == "PRPath":
        v = interpolate_records(op.points, a, slice(3, 7))
        return v[:3], v[3:]
    if kind == "Scaler" or kind == "Opacator":
        return interpolate_records(op.points, a)[0]
    raise TypeError(f"{kind} has no control-value spline")


def value_array(op: Any, alphas):
    """`value_at` for a numpy array of alphas: an (N, k) float64 array (N for Scaler/Opacator).

    Columns as `value_at` returns them (PRPath: x, y, z, qx, qy, qz, qw);
    quaternions slerped along the shorter arc and normalized, like `quat.interpolate`.
    """
    import numpy as np
    kind = op.KIND
    if kind not in ("PPath", "RPath", "PRPath", "Scaler", "Colorer", "Opacator"):
        raise TypeError(f"{kind} has no control-value spline")
    if not op.points:
        raise ValidationError("an elemental operator without control points has no value",
                              code="HW-E-ALPHA-EMPTY")
    a = np.asarray(alphas, dtype=np.float64)
    pts = np.asarray(op.points, dtype=np.float64)
    knots, values = pts[:, 0], pts[:, 1:]
    q = _QUATERNION_COLUMNS.get(kind)
    n = len(knots)
    if n == 1:
        out = np.broadcast_to(values[0], a.shape + values.shape[1:]).copy()
    else:
        i = np.clip(np.searchsorted(knots, a, side="right") - 1, 0, n - 2)
        span = knots[i + 1] - knots[i]
        with np.errstate(over="ignore", invalid="ignore"):  # rows outside the knots are masked next
            w = np.where(span > 0.0, (a - knots[i]) / np.where(span > 0.0, span, 1.0), 0.0)
        first = a <= knots[0]
        i = np.where(first, 0, i)
        w = np.where(first, 0.0, w)
        last = a >= knots[-1]
        i = np.where(last, n - 1, i)
        w = np.where(last, 0.0, w)
        v0, v1 = values[i], values[np.minimum(i + 1, n - 1)]
        out = v0 * (1.0 - w)[..., None] + v1 * w[..., None]
        if q is not None:
            out[..., q] = _slerp_array(v0[..., q], v1[..., q], w)
    if q is not None:
        out[..., q] = _unit_rows(out[..., q])
    return out[..., 0] if kind in ("Scaler", "Opacator") else out


_QUATERNION_COLUMNS = {"RPath": slice(0, 4), "PRPath": slice(3, 7)}


def _unit_rows(q):
    """Rows normalized; zero rows become the identity (as `quat.normalize`)."""
    import numpy as np
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(n > 0.0, q / np.where(n > 0.0, n, 1.0), np.array(quat.IDENTITY))


def _slerp_array(a, b, t):
    """Row-wise `quat.interpolate` (inputs normalized first)."""
    import numpy as np
    a, b = _unit_rows(a), _unit_rows(b)
    dot = np.sum(a * b, axis=-1)
    b = np.where((dot < 0.0)[..., None], -b, b)
    dot = np.abs(dot)
    near = dot > 0.9995
    theta = np.arccos(np.minimum(dot, 1.0))
    sin_theta = np.where(near, 1.0, np.sin(theta))
    u = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / sin_theta)
    v = np.where(near, t, np.sin(t * theta) / sin_theta)
    return a * u[..., None] + b * v[..., None]


def operator_transform(op: Any, a: float) -> GenOri:
    """The gen_ori a transform operator applies inside its group at alpha `a` (spec 7.3-7.7)."""
    kind = op.KIND
    if kind == "PPath":
        p, p0 = value_at(op, a), op.points[0][1:4]
        return GenOri(translation=tuple(x - y for x, y in zip(p, p0)))
    if kind == "RPath":
        return GenOri(rotation=value_at(op, a))
    if kind == "PRPath":
        p, q = value_at(op, a)
        p0 = op.points[0][1:4]
        return GenOri(translation=tuple(x - y for x, y in zip(p, p0)), rotation=q)
    if kind == "Scaler":
        return GenOri(scale=value_at(op, a))
    raise TypeError(f"{kind} does not animate a transform")


# --- switches ---------------------------------------------------------------------


def _round_index(a: float, count: int) -> int:
    """0-based index of `count` equal steps: floor(a * (count - 1) + 0.49), clamped."""
    if count <= 1:
        return 0
    return min(count - 1, max(0, math.floor(a * (count - 1) + 0.49)))


def tloop_index(a: float, number_of_children: int) -> int | None:
    """Index in the parent's children (1 .. n-1) that a TLoop shows at alpha `a` (spec 7.10).

    `number_of_children` is the parent's child count including the TLoop.
    The spec's formula ``1 + floor(a * (number_of_children - 1) + 0.49)`` would
    pass the last child at a = 1 if number_of_children counted the TLoop, and
    the spec says the index runs from 1 to n-1; so hwtool reads it with
    number_of_children = the n-1 children being switched:
    ``1 + floor(a * (n - 2) + 0.49)`` -- the first and last child at alpha 0
    and 1, the others evenly between.  None when there is nothing to show.
    """
    switched = number_of_children - 1
    if switched < 1:
        return None
    return 1 + _round_index(a, switched)


def movie_frame(a: float, number_of_frames: int) -> int | None:
    """0-based frame a Movie shows at alpha `a`, rounded like TLoop (spec 7.11); None without frames."""
    if number_of_frames < 1:
        return None
    return _round_index(a, number_of_frames)


def lod_child(distances, distance: float, number_of_children: int | None = None) -> int:
    """Index in the parent's children a LOD shows at viewer `distance` (spec 7.13).

    The index of the first distance smaller than `distance`; 0 (the LOD
    itself) means show nothing (farther than distances[0]); when no distance
    is smaller the index is len(distances), the last and finest level.
    Children 1, 2, ... thus go from coarse (far) to fine (near).  With
    `number_of_children` (including the LOD) the result is clamped to the
    last child.
    """
    index = len(distances)
    for i, d in enumerate(distances):
        if d < distance:
            index = i
            break
    if number_of_children is not None:
        index = min(index, number_of_children - 1)
    return max(index, 0)


# --- Java control (spec 10.3.3) ---------------------------------------------------


def resumed_time_zero(time_zero: float, paused_at: float, resumed_at: float) -> float:
    """time_zero after HSJPauseAni(obj, 0): offset by exactly the paused time span.

    While paused, a browser shows ``alpha(op, paused_at)``; after resuming
    with this time_zero, ``alpha(op', resumed_at) == alpha(op, paused_at)``.
    """
    return time_zero + (resumed_at - paused_at)


class _Timing:
    __slots__ = ("waveform", "time_zero", "phase", "forward_time", "backward_time",
                 "forward_wait", "backward_wait")

    def __init__(self, op, **changes):
        for name in self.__slots__:
            setattr(self, name, changes.get(name, getattr(op, name)))


def continuous_time_zero(op: Any, t: float, **new_timing: float) -> float:
    """time_zero that keeps alpha(t) when forward/backward times or waits change (HSJSetAniFBT/FBW).

    `new_timing` holds any of forward_time, backward_time, forward_wait,
    backward_wait.  The operator keeps its place: the same segment of the
    cycle (rising, waiting, falling) at the same fraction of it, so alpha
    and the direction of change are continuous (spec 10.3.3: no first-order
    discontinuity).  Before the start nothing moves (time_zero is kept);
    after a one-shot's end it stays ended.  A segment whose new duration is
    0 cannot hold an intermediate alpha; the operator then jumps to its end.
    """
    allowed = {"forward_time", "backward_time", "forward_wait", "backward_wait"}
    unknown = set(new_timing) - allowed
    if unknown:
        raise TypeError(f"unknown timing values: {', '.join(sorted(unknown))}")
    where, frac, _ = _cycle_position(op, t)
    if where == "before":
        return op.time_zero
    new = _Timing(op, **new_timing)
    segments, looping = _segments(new.waveform, *_durations(new))
    if where == "after":  # at the final value: the end of the last ramp (one-shot: of everything)
        tau = sum(d for d, _, _ in (segments[:-1] if looping else segments))
    else:
        tau = sum(d for d, _, _ in segments[:where]) + frac * segments[where][0]
    return _settle(new, t, alpha(op, t), t - op.phase - tau)


def _settle(new: _Timing, t: float, target: float, time_zero: float) -> float:
    """Nudge `time_zero` by a few ulps when rounding put t across a segment boundary."""
    best, best_err = time_zero, math.inf
    for direction in (-math.inf, math.inf):
        candidate = time_zero
        for _ in range(4):
            new.time_zero = candidate
            err = abs(alpha(new, t) - target)
            if err < best_err:
                best, best_err = candidate, err
            if err <= 1e-12:
                return candidate
            candidate = math.nextafter(candidate, direction)
    return best
