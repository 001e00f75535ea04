"""OBJ and USD import speed: `hwtool convert` beside `gltfpack -cc` on the same OBJ.

Inputs: a generated icosphere (trimesh icosphere(7), 327,680 triangles) written as OBJ,
spot_triangulated.obj (shared fixtures) and teapot.usda, the largest USD fixture
(25,200 triangles; gltfpack reads no USD, so it has no peer number).  Each command runs
in its own process; wall and CPU time are the best of `--repeat` runs (CPU time is the
steadier number on a loaded machine), peak memory the child's max RSS.  Usage:

    python benchmarks/bench_obj_usd_import.py [--gltfpack PATH] [--repeat 3]

Prints one Markdown table row per input (for BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "fixtures"


def run(cmd: list[str]) -> tuple[float, float, float]:
    """(wall s, CPU s, peak RSS MiB) of one child process (its own rusage, via wait4)."""
    with tempfile.TemporaryFile() as err_file:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err_file)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        err_file.seek(0)
        err = err_file.read().decode(errors="replace")
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {err.strip()[:400]}")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0


def best(cmd: list[str], repeat: int) -> tuple[float, float, float]:
    """Best wall and CPU time over `repeat` runs (the first also warms numba's cache), peak RSS."""
    results = [run(cmd) for _ in range(repeat)]
    return min(r[0] for r in results), min(r[1] for r in results), max(r[2] for r in results)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--gltfpack", default=shutil.which("gltfpack")
                        or "/tmp/gltfbench/node_modules/.bin/gltfpack")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="hwbench-"))
    import trimesh

    ico = work / "icosphere7.obj"
    trimesh.creation.icosphere(7).export(ico)
    inputs = [(ico, 327_680), (SHARED / "obj/common-3d-test-models/spot/spot_triangulated.obj", 5_856),
              (SHARED / "usd/usd-wg/test_assets/_common/teapot.usda", 25_200)]
    print("| input | triangles | hwtool wall s | hwtool CPU s | hwtool peak MiB | gltfpack -cc wall s | "
          "gltfpack CPU s | gltfpack peak MiB | CPU ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for path, tris in inputs:
        if not path.exists():
            continue
        hw = best([sys.executable, "-m", "hwtool", "-q", "convert", str(path), "-o",
                   str(work / (path.stem + ".hwb"))], args.repeat)
        peer = None
        if path.suffix == ".obj" and args.gltfpack and os.path.exists(args.gltfpack):
            peer = best([args.gltfpack, "-cc", "-i", str(path), "-o", str(work / (path.stem + ".glb"))],
                        args.repeat)
        if peer:
            print(f"| {path.name} | {tris:,} | {hw[0]:.2f} | {hw[1]:.2f} | {hw[2]:.0f} | {peer[0]:.2f} | "
                  f"{peer[1]:.2f} | {peer[2]:.0f} | {hw[1] / peer[1]:.1f}x |")
        else:
            print(f"| {path.name} | {tris:,} | {hw[0]:.2f} | {hw[1]:.2f} | {hw[2]:.0f} | "
                  "n/a (no USD reader) | | | |")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
