"""`hwtool diff A B`: how far two assets differ, geometrically and visually.

The geometric half is `geodiff.compare`.  The visual half renders both assets
from the *same* cameras -- A's automatic framing, from the front (azimuth 30)
and the back (210 degrees), at time 0 and, when either asset animates, also
half way and at the end of the longer animation -- with clip distances
covering both, and reports the PSNR of each pair and the worst one.  The
comparison sheet has one row per camera and time: A, B, and the heat map of
their difference (`compare.heat_map`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..api import read_scene
from ..diagnostics import Diagnostics
from ..options import ConvertOptions
from . import compare, geodiff
from .frame import Frame
from .render import render
from .session import Previewer, with_clip_distances

AZIMUTHS = (30.0, 210.0)


@dataclasses.dataclass
class DiffResult:
    report: dict
    rows: list  # [[image_a, image_b, heat], ...]

    def sheet(self) -> np.ndarray:
        return compare.sheet(self.rows)


def diff_times(length: float) -> list[float]:
    if length <= 0:
        return [0.0]
    return [0.0, length / 2.0, length]


def diff_assets(path_a: str | Path, path_b: str | Path, *, options: ConvertOptions | None = None,
                diag: Diagnostics | None = None, size: tuple[int, int] = (256, 192),
                samples: int = 4) -> DiffResult:
    options = options or ConvertOptions()
    diag = diag if diag is not None else Diagnostics()
    scene_a = read_scene(path_a, options, diag)
    scene_b = read_scene(path_b, options, diag)
    prev_a = Previewer(scene_a, source=path_a, options=options, diag=diag)
    prev_b = Previewer(scene_b, source=path_b, options=options, diag=diag)
    report = {"geometry": geodiff.compare(prev_a.evaluator.frame(0.0, None), prev_b.evaluator.frame(0.0, None),
                                          scene_a, scene_b)}
    lengths = report["geometry"]["animation_length_s"]
    width, height = size
    views, rows = [], []
    for t in diff_times(max(lengths["a"], lengths["b"])):
        for azimuth in AZIMUTHS:
            camera = prev_a.camera(t, width, height, azimuth=azimuth)
            frame_a = prev_a.evaluator.frame(t, camera)
            frame_b = prev_b.evaluator.frame(t, camera)
            both = Frame(meshes=frame_a.meshes + frame_b.meshes, environment=frame_a.environment)
            camera = with_clip_distances(camera, both, width / height)
            image_a = render(frame_a, camera, width, height, samples).image
            image_b = render(frame_b, camera, width, height, samples).image
            views.append({"time": t, "azimuth_deg": azimuth, "psnr_db": compare.psnr(image_a, image_b)})
            rows.append([image_a, image_b, compare.heat_map(image_a, image_b)])
    report["visual"] = {"width": width, "height": height, "samples": samples, "views": views,
                        "min_psnr_db": min(v["psnr_db"] for v in views)}
    return DiffResult(report, rows)
