"""LOD chain building: hwtool --lod against gltfpack -si (meshoptimizer's simplifier) in one run.

    python benchmarks/lod_bench.py [MESH] [--gltfpack PATH]

MESH (default fixtures/meshes/bun_zipper.ply) is written once as a GLB both tools
read.  hwtool builds the chain 1, 0.5, 0.25, 0.1 in one `convert --lod` (simplify and
measure every level, encode, write .hwb); gltfpack writes one simplified GLB per
level (-si 0.5, 0.25, 0.1; -noq so positions stay float).  Reported: wall time and
peak RSS per command (GNU time; hwtool's after one warm-up run, so numba's caches
are filled), hwtool's build_lods time alone, triangles per level, and the symmetric
Hausdorff error of each level (hwtool's own measure, applied to both outputs).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LEVELS = (0.5, 0.25, 0.1)


def timed(cmd: list[str]) -> tuple[float, float, float, str]:
    """(wall s, CPU s, peak RSS MiB, stdout) of one command under /usr/bin/time -v."""
    start = time.perf_counter()
    run = subprocess.run(["/usr/bin/time", "-v", *cmd], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    peak = float(re.search(r"Maximum resident set size \(kbytes\): (\d+)", run.stderr).group(1)) / 1024
    cpu = sum(float(re.search(rf"{k} time \(seconds\): ([0-9.]+)", run.stderr).group(1)) for k in ("User", "System"))
    return wall, cpu, peak, run.stdout


def glb_triangles(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    mesh = trimesh.load(path, force="mesh")
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)


def _build_lods_seconds(source: Path) -> tuple[float, float]:
    """(wall, CPU) seconds inside build_lods alone (simplify + measure + encode the levels)."""
    from hwtool.api import read_scene
    from hwtool.diagnostics import Diagnostics
    from hwtool.optimize.lod import build_lods
    from hwtool.options import ConvertOptions

    options = ConvertOptions(lod=(1.0, *LEVELS))
    scene = read_scene(source, options, Diagnostics(echo=False))
    start, cpu = time.perf_counter(), time.process_time()
    build_lods(scene, options, Diagnostics(echo=False))
    return time.perf_counter() - start, time.process_time() - cpu


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("mesh", nargs="?", default=str(ROOT / "fixtures" / "meshes" / "bun_zipper.ply"))
    parser.add_argument("--gltfpack", default=shutil.which("gltfpack") or "/tmp/bench/node_modules/.bin/gltfpack")
    args = parser.parse_args()

    import trimesh

    from hwtool.optimize.meshdistance import hausdorff

    work = Path(tempfile.mkdtemp(prefix="lodbench."))
    source = work / "mesh.glb"
    trimesh.load(args.mesh, force="mesh").export(source)
    full_p, full_t = glb_triangles(source)
    diagonal = float(np.linalg.norm(full_p.max(0) - full_p.min(0)))
    results = {"mesh": Path(args.mesh).name, "triangles": int(len(full_t))}

    cmd = [sys.executable, "-m", "hwtool", "convert", str(source), "-o", str(work / "lod.hwb"),
           "--lod", "1," + ",".join(map(str, LEVELS)), "--json"]
    subprocess.run(cmd, capture_output=True, check=True)          # warm numba's on-disk caches
    wall, cpu, peak, out = timed(cmd)
    report = json.loads(out)
    levels = report["stats"]["lod"]["meshes"][0]["levels"][1:]
    lods_wall, lods_cpu = _build_lods_seconds(source)
    results["hwtool"] = {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "peak_mib": round(peak),
                         "build_lods_wall_s": round(lods_wall, 2), "build_lods_cpu_s": round(lods_cpu, 2),
                         "levels": [{"fraction": lv["fraction"], "triangles": lv["triangles"],
                                     "error_pct_diag": round(100 * lv["error_fraction_of_diagonal"], 3)}
                                    for lv in levels]}
    if Path(args.gltfpack).exists():
        total_wall, total_cpu, max_peak, packs = 0.0, 0.0, 0.0, []
        for f in LEVELS:
            target = work / f"pack_{f}.glb"
            wall, cpu, peak, _ = timed([args.gltfpack, "-i", str(source), "-o", str(target), "-si", str(f), "-noq"])
            total_wall += wall
            total_cpu += cpu
            max_peak = max(max_peak, peak)
            p, t = glb_triangles(target)
            packs.append({"fraction": f, "triangles": int(len(t)),
                          "error_pct_diag": round(100 * hausdorff(full_p, full_t, p, t) / diagonal, 3)})
        results["gltfpack"] = {"wall_s": round(total_wall, 2), "cpu_s": round(total_cpu, 2),
                               "peak_mib": round(max_peak), "levels": packs}
    print(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
