"""Issue 4 follow-ups: GPU-instancing export beside `gltfpack -mi`, and the USD crate probe's cost.

1. A forest: one 960-triangle Prototype drawn by N still Instances with random
   translation, rotation and uniform scale.  hwtool writes it as glTF with
   EXT_mesh_gpu_instancing (one node) and, for comparison, with the fold
   switched off (one node per Instance sharing the mesh); gltfpack 1.3
   (`-mi -noq`: instancing on, no quantization, so sizes compare) packs the
   shared-mesh file in the same run.
2. The child-process probe that guards usd-core's crate reader
   (`hwtool.importers.usd_stage.probe_in_child`): wall and child CPU time on
   small crate files, and `usd.read` in-process with and without it.

    python benchmarks/bench_instancing_probe.py [--gltfpack path/to/cli.js] [--instances 1000]

Prints Markdown tables (for BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def forest(count: int):
    from hwtool.compress.geom import make_geom
    from hwtool.model import GenOri, Group, HRoot, Instance, Prototype, Scene

    rings, segments = 16, 32
    theta = np.linspace(0, math.pi, rings + 1)[:, None]
    phi = np.linspace(0, 2 * math.pi, segments + 1)[None, :]
    p = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta) + 0 * phi, np.sin(theta) * np.sin(phi)], -1)
    p = p.reshape(-1, 3)
    w = segments + 1
    tris = [(i * w + j, i * w + j + 1, (i + 1) * w + j) for i in range(rings) for j in range(segments)]
    tris += [(i * w + j + 1, (i + 1) * w + j + 1, (i + 1) * w + j) for i in range(rings) for j in range(segments)]
    proto = Prototype(name="tree", children=[make_geom(p * 10, np.array(tris), normals=p, name="crown")])
    rng = np.random.default_rng(1)
    uses = []
    for _ in range(count):
        axis = rng.normal(size=3)
        uses.append(Instance(name="tree", prototype=proto, transform=GenOri.from_axis_angle(
            axis / np.linalg.norm(axis), float(rng.uniform(0, 6)), translation=tuple(rng.uniform(-5000, 5000, 3)),
            scale=float(rng.uniform(0.5, 2)))))
    return Scene([HRoot(name="forest", children=[proto, Group(name="wood", children=uses)])])


def glb_json(path: Path) -> dict:
    data = path.read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20:20 + length])


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bench_instancing(count: int, gltfpack: list[str] | None, scratch: Path) -> None:
    from hwtool.diagnostics import Diagnostics
    from hwtool.exporters import gltf

    scene = forest(count)
    rows = []
    inst, shared = scratch / "instanced.glb", scratch / "shared.glb"
    t = best(lambda: gltf.write(scene, inst, None, Diagnostics(echo=False)), 3)
    rows.append(("hwtool, EXT_mesh_gpu_instancing", inst, t))
    fold = gltf.fold_gpu_instances
    gltf.fold_gpu_instances = lambda tree: 0
    try:
        t = best(lambda: gltf.write(scene, shared, None, Diagnostics(echo=False)), 3)
    finally:
        gltf.fold_gpu_instances = fold
    rows.append(("hwtool, fold off (a node per Instance)", shared, t))
    if gltfpack:
        packed = scratch / "gltfpack.glb"
        t = best(lambda: subprocess.run([*gltfpack, "-i", str(shared), "-o", str(packed), "-mi", "-noq"],
                                        check=True, capture_output=True), 3)
        rows.append(("gltfpack -mi -noq (of the fold-off file)", packed, t))
    print(f"\n{count} instances of one 960-triangle mesh\n")
    print("| writer | wall s (best of 3) | .glb bytes | JSON bytes | nodes | instanced nodes |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, path, t in rows:
        doc = glb_json(path)
        instanced = sum(1 for n in doc["nodes"] if "EXT_mesh_gpu_instancing" in n.get("extensions", {}))
        print(f"| {label} | {t:.3f} | {path.stat().st_size:,} | {len(json.dumps(doc)):,} | "
              f"{len(doc['nodes'])} | {instanced} |")


def child_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def bench_probe(repeat: int) -> None:
    from hwtool.diagnostics import Diagnostics
    from hwtool.importers import usd, usd_stage
    from hwtool.options import ConvertOptions

    files = ["tinyusdz/models/translated-cube.usdc", "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz",
             "tinyusdz/models/texture-cat-plane.usdz"]
    print("\n| file | bytes | probe wall s | probe child CPU s | usd.read with probe s | without s |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in files:
        path = ROOT / "fixtures" / "usd" / name
        usd_stage.probe_in_child(path)   # warm the page cache
        walls, cpus = [], []
        for _ in range(repeat):
            c0, t0 = child_cpu(), time.perf_counter()
            usd_stage.probe_in_child(path)
            walls.append(time.perf_counter() - t0)
            cpus.append(child_cpu() - c0)
        read = lambda: usd.read(path, ConvertOptions(), Diagnostics(echo=False))  # noqa: E731
        read()
        with_probe = best(read, repeat)
        needs = usd_stage.needs_probe
        usd_stage.needs_probe = lambda p: False
        try:
            without = best(read, repeat)
        finally:
            usd_stage.needs_probe = needs
        print(f"| {name} | {path.stat().st_size:,} | {min(walls):.3f} | {min(cpus):.3f} | "
              f"{with_probe:.3f} | {without:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gltfpack", default=None, help="gltfpack binary or its npm cli.js")
    ap.add_argument("--instances", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    gltfpack = None
    if args.gltfpack:
        gltfpack = ["node", args.gltfpack] if args.gltfpack.endswith(".js") else [args.gltfpack]
    elif shutil.which("gltfpack"):
        gltfpack = ["gltfpack"]
    with tempfile.TemporaryDirectory() as scratch:
        bench_instancing(args.instances, gltfpack, Path(scratch))
    bench_probe(args.repeat)


if __name__ == "__main__":
    main()
