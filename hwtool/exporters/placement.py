"""Refuse to export a scene whose placement or timing interchange formats cannot hold.

.hwb stores transforms and operator times in float64 and keeps infinities
(only NaN is refused; the file is lossless), but glTF and USD store points,
transforms and key times in float32 and JSON has no infinity: an infinite or
1e308 translation or scale made the exporters overflow (numpy warnings on
stderr, "Out of range float values are not JSON compliant"), an infinite or
1e308 operator time broke the keyframe sampling (NaN to int, MemoryError),
and a loop of 1e-308 s in a clip of seconds asked for 1e308 cycles of keys.
`check_placement` bounds, for every node of an `ExportTree`, how far from
the origin its frame and its geometry can reach and how large its scale can
grow, using plain float arithmetic (no overflow warnings), against what the
target holds (`ExportRange`: glTF float32 throughout, USD double-precision
xforms around float32 points, OBJ float64 text), checks every operator's
times, and raises one `ValidationError` (``HW-E-EXPORT-RANGE``)
or `LimitError` (``HW-E-LIMIT-KEYS``) at the first node out of range.
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import LimitError, ValidationError, at_node
from ..model import animation as anim

FLOAT32_LIMIT = 1e38        # below float32's largest value (3.4e38), with room for sums
FLOAT64_LIMIT = 1e300       # below float64's largest value (1.8e308), the same
CUBE_RADIUS = math.sqrt(3)  # a compressed stream's points lie in the unit cube (spec 12.2)
CM = " cm from the origin"
MAX_EXPORT_CYCLES = 100_000  # loops of one operator in the exported clip (each cycle is a few keys)
TIMES = ("time_zero", "phase", "forward_time", "backward_time", "forward_wait", "backward_wait")


@dataclasses.dataclass(frozen=True)
class ExportRange:
    """What a target format holds: how far node frames may reach (world, accumulated), how far a
    Geom's points may reach in its node's frame, and whether key times are written."""

    frames: float = FLOAT64_LIMIT   # USD: double-precision xform ops
    points: float = FLOAT32_LIMIT   # USD, glTF: float32 points
    animated: bool = True           # key times, float32 in glTF: operator times within FLOAT32_LIMIT


GLTF_RANGE = ExportRange(frames=FLOAT32_LIMIT)
OBJ_RANGE = ExportRange(points=FLOAT64_LIMIT, animated=False)    # world positions as text, time 0


def check_placement(tree, limits: ExportRange = ExportRange()) -> None:
    """Raise ``HW-E-EXPORT-RANGE`` when some node of `tree` is not finite or reaches past `limits`."""
    prefix = f"{tree.name}/" if tree.name else ""
    stack = [(root, prefix + (root.name or "root"), 0.0, 1.0) for root in reversed(tree.roots)]
    frames = limits.frames
    while stack:
        node, path, reach, scale = stack.pop()
        reach, scale = _step(node.transform, reach, scale, path, frames)
        for op in node.operators:
            _check_times(op, tree.clip_length, path, limits.animated)
            reach, scale = _operator_step(op, reach, scale, path, frames)
        if node.switch is not None:
            _check_times(node.switch[0], tree.clip_length, path, limits.animated)
        if node.instances:
            bounds = [_step(g, reach, scale, path, frames) for g in node.instances]
            reach, scale = max(b[0] for b in bounds), max(b[1] for b in bounds)
        for prim in node.primitives:
            for op in prim.color_operators:
                _check_times(op, tree.clip_length, path, limits.animated)
            local, _ = _step(prim.geom.transform, 0.0, 1.0, path, limits.points)
            local += abs(prim.geom.transform.scale) * CUBE_RADIUS
            what = f"geometry '{prim.geom.name}' reaches"
            _check(local, what, path, limits.points, " cm from its node")
            _check(reach + scale * local, what, path, frames, CM)
        for child in reversed(node.children + node.lod_levels):
            stack.append((child, f"{path}/{child.name}", reach, scale))


def _step(g, reach: float, scale: float, path: str, limit: float) -> tuple[float, float]:
    """Reach and scale of a frame placed by gen_ori `g` inside a frame of `reach` and `scale`."""
    numbers = (*g.translation, *g.rotation, g.scale)
    if not all(math.isfinite(v) for v in numbers):
        raise ValidationError(f"transform {_describe(g)} is not finite; interchange formats cannot hold it",
                              code="HW-E-EXPORT-RANGE", where=at_node(path))
    reach = reach + scale * _length(g.translation)
    scale = scale * abs(g.scale)
    _check(reach, "the frame lies", path, limit, CM)
    _check(scale, "the frame's scale is", path, limit)
    return reach, scale


def _operator_step(op, reach: float, scale: float, path: str, limit: float) -> tuple[float, float]:
    """The same for a transform operator's keys (spec 7.4-7.7): a PPath/PRPath moves its group by
    up to twice its farthest key (value minus first key), a Scaler scales it by up to its largest key."""
    offset, factor = 0.0, 1.0
    for row in getattr(op, "points", ()):
        if not all(math.isfinite(v) for v in row):
            raise ValidationError(f"{op.KIND} key {tuple(row)!r} is not finite; interchange formats "
                                  "cannot hold it", code="HW-E-EXPORT-RANGE", where=at_node(path))
        if op.KIND in ("PPath", "PRPath"):
            offset = max(offset, 2.0 * _length(row[1:4]))
        elif op.KIND == "Scaler":
            factor = max(factor, abs(row[1]))
    reach = reach + scale * offset
    scale = scale * factor
    _check(reach, f"{op.KIND} keys move the frame", path, limit, CM)
    _check(scale, f"{op.KIND} keys scale the frame", path, limit)
    return reach, scale


def _check_times(op, clip_length: float, path: str, animated: bool) -> None:
    """An operator's times are finite, its cycle and the clip fit float32, and the clip holds
    at most `MAX_EXPORT_CYCLES` of its cycles (spec 7.1.2-7.1.4)."""
    for name in TIMES:
        value = getattr(op, name)
        if not math.isfinite(value):
            raise ValidationError(f"{op.KIND} {name} {value!r} is not finite; interchange formats cannot "
                                  "hold it", code="HW-E-EXPORT-RANGE", where=at_node(path))
    if not animated:
        return
    segments, looping = anim._segments(op.waveform, *anim._durations(op))
    period = sum(d for d, _, _ in segments)
    _check(period + abs(op.time_zero) + abs(op.phase), f"{op.KIND} times reach", path, FLOAT32_LIMIT, " s")
    _check(clip_length, "the exported clip lasts", path, FLOAT32_LIMIT, " s")
    if looping and period > 0.0 and clip_length / period > MAX_EXPORT_CYCLES:
        raise LimitError(f"{op.KIND} loops every {period:.3g} s: {clip_length / period:.3g} cycles in the "
                         f"exported {clip_length:.3g} s clip, more than {MAX_EXPORT_CYCLES:,} cycles of keys",
                         code="HW-E-LIMIT-KEYS", where=at_node(path))


def _length(v) -> float:
    """Euclidean length without squaring overflow (components scaled by the largest first)."""
    big = max(abs(x) for x in v)
    if big == 0.0 or not math.isfinite(big):
        return big
    return big * math.sqrt(sum((x / big) ** 2 for x in v))


def _check(value: float, what: str, path: str, limit: float, unit: str = "") -> None:
    """`what` is a phrase ending in a verb ("the frame lies"), `unit` what follows the number."""
    if not value <= limit:
        precision = "float32" if limit <= FLOAT32_LIMIT else "float64"
        raise ValidationError(f"{what} {value:.3g}{unit}, beyond the {precision} range the target format "
                              f"holds ({limit:g})", code="HW-E-EXPORT-RANGE", where=at_node(path))


def _describe(g) -> str:
    return f"(translation {g.translation}, rotation {g.rotation}, scale {g.scale})"
