"""LOD chains of one triangle mesh: simplified levels, their measured error, switch distances.

Spec 7.13: a LOD operator holds monotonically decreasing distances; the index
of the first distance *less than* the viewer's distance selects the child of
the group to display, and index 0 (the operator itself) means "display
nothing".  So with the levels ordered coarsest first, distances are

    [d_cull, d(e_coarsest), ..., d(e_second_finest)]

where ``d(e)`` is the distance at which a geometric error ``e`` projects to at
most `REFERENCE.pixels` pixel at the reference field of view and image height,
``d(e) = e * height / (2 * tan(fov / 2) * pixels)``, and ``d_cull`` is the
distance at which the whole mesh (its bounding-box diagonal) shrinks to that
size.  No distance is below a viewer closer than d(e_second_finest), so the
model's `lod_child` gives len(distances), the last child: the finest level,
however close the viewer gets (one distance per level, as validation wants).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .meshdistance import SurfaceDistance, surface_samples
from .simplify import SimplifiedMesh, simplify

SEARCH_SAMPLES = 4_000      # samples while searching for a target error (then measured fully)
MEASURE_SAMPLES = 20_000
ERROR_LEVELS = 4            # --lod-error: levels at E, 2E, 4E, 8E besides the full mesh
MIN_TRIANGLES = 8


@dataclass(frozen=True)
class Reference:
    """The viewing condition switch distances are derived for."""

    fov_degrees: float = 60.0     # vertical field of view
    image_height: int = 1080      # pixels
    pixels: float = 1.0           # projected error allowed at the switch

    def distance(self, error: float) -> float:
        """Distance at which a length `error` projects to `pixels` pixels."""
        return error * self.image_height / (2.0 * math.tan(math.radians(self.fov_degrees) / 2.0) * self.pixels)

    def to_json(self) -> dict:
        return {"fov_degrees": self.fov_degrees, "image_height": self.image_height,
                "pixels": self.pixels}


REFERENCE = Reference()


@dataclass
class Level:
    fraction: float          # requested fraction of triangles kept (or the one found)
    mesh: SimplifiedMesh
    error: float             # symmetric Hausdorff distance to the full mesh, model units

    @property
    def triangles(self) -> int:
        return len(self.mesh.triangles)


class _Measure:
    """Hausdorff distance of candidate meshes to one fixed full mesh (its samples reused)."""

    def __init__(self, positions, triangles, samples):
        self.samples = samples
        self.full = SurfaceDistance(positions, triangles)
        self.full_points, _ = surface_samples(positions, np.asarray(triangles), samples, seed=11)

    def __call__(self, mesh: SimplifiedMesh) -> float:
        if len(mesh.triangles) == 0:
            return float("inf")
        level = SurfaceDistance(mesh.positions, mesh.triangles)
        points, _ = surface_samples(mesh.positions, mesh.triangles, self.samples, seed=11)
        return float(max(self.full(points).max(), level(self.full_points).max()))


def chain_by_fractions(positions, triangles, fractions, backend="fast-simplification") -> list[Level]:
    """One level per fraction of triangles kept, finest first, each measured against the full mesh."""
    measure = _Measure(positions, triangles, MEASURE_SAMPLES)
    levels = []
    for fraction in sorted(set(fractions), reverse=True):
        mesh = simplify(positions, triangles, fraction, backend)
        error = 0.0 if len(mesh.triangles) == len(triangles) and fraction >= 1.0 else measure(mesh)
        levels.append(Level(fraction, mesh, error))
    return levels


def chain_by_error(positions, triangles, max_error: float, backend="fast-simplification") -> list[Level]:
    """The full mesh, then the coarsest simplifications within max_error, 2x, 4x, 8x (finest first).

    Each level is found by bisection on the fraction kept (errors grow as
    fewer triangles are kept); levels that save under 10 % of the triangles
    of the level before are left out.
    """
    count = len(triangles)
    levels = [Level(1.0, simplify(positions, triangles, 1.0), 0.0)]
    search = _Measure(positions, triangles, SEARCH_SAMPLES)
    measure = _Measure(positions, triangles, MEASURE_SAMPLES)
    high = 1.0
    for k in range(ERROR_LEVELS):
        target = max_error * 2 ** k
        low_fraction = MIN_TRIANGLES / count
        if low_fraction >= high:
            break
        found = _coarsest_within(positions, triangles, target, low_fraction, high, search, backend)
        # the search measures with fewer samples: confirm with the full measure, finer if needed
        level = None
        for _ in range(4):
            if found is None:
                break
            fraction, mesh = found
            error = measure(mesh)
            if error <= target:
                level = Level(fraction, mesh, error)
                break
            fraction = math.sqrt(fraction * high)
            found = (fraction, simplify(positions, triangles, fraction, backend))
        if level is None or level.triangles > 0.9 * levels[-1].triangles:
            continue
        levels.append(level)
        high = level.fraction
    return levels


def _coarsest_within(positions, triangles, target, low, high, search, backend):
    """(fraction, mesh) of the fewest triangles whose searched error is <= target, by bisection."""
    best, lo, hi = None, math.log(low), math.log(high)
    for _ in range(7):
        mid = math.exp((lo + hi) / 2)
        mesh = simplify(positions, triangles, mid, backend)
        if search(mesh) <= target:
            best, hi = (mid, mesh), math.log(mid)
        else:
            lo = math.log(mid)
    return best


def switch_distances(levels_finest_first: list[Level], diagonal: float, scale: float = 1.0,
                     reference: Reference = REFERENCE) -> list[float]:
    """Spec 7.13 distances for children ordered coarsest first (see module doc).

    `scale` converts model units of the mesh to the units the viewer's
    distance is measured in.  Errors must increase from level to level
    (`drop_dominated`), so the distances strictly decrease.
    """
    errors = [lv.error for lv in levels_finest_first]
    coarse_first = errors[::-1]
    distances = [reference.distance(max(diagonal, coarse_first[0]) * scale)]
    distances += [reference.distance(e * scale) for e in coarse_first[:-1]]
    return distances


def drop_dominated(levels_finest_first: list[Level]) -> tuple[list[Level], list[Level]]:
    """(kept, dropped): a level is dropped when a coarser one is at least as accurate.

    Such a level would never be the best choice at any distance (the coarser
    one has fewer triangles and no more error), and keeping it would give two
    equal switch distances.  The full mesh (first) is always kept.
    """
    kept, dropped = [levels_finest_first[0]], []
    rest = levels_finest_first[1:]
    for i, level in enumerate(rest):
        coarser = rest[i + 1:]
        if level.error <= kept[-1].error or any(c.error <= level.error for c in coarser):
            dropped.append(level)
        else:
            kept.append(level)
    return kept, dropped
