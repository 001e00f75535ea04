"""GPU-instancing export beside `gltfpack -mi` (the USD crate probe: bench_usd_probe.py).

A forest: one 960-triangle Prototype drawn by N still Instances with random
translation, rotation and uniform scale.  hwtool writes it as glTF with
EXT_mesh_gpu_instancing (one node) and, for comparison, with the fold
switched off (one node per Instance sharing the mesh); gltfpack 1.3
(`-mi -noq`: instancing on, no quantization, so sizes compare) packs the
shared-mesh file in the same run.

    python benchmarks/bench_instancing.py [--gltfpack path/to/cli.js] [--instances 1000]

Prints Markdown tables (for BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import json
import math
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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gltfpack", default=None, help="gltfpack binary or its npm cli.js")
    ap.add_argument("--instances", type=int, default=1000)
    args = ap.parse_args()
    gltfpack = None
    if args.gltfpack:
        gltfpack = ["node", args.gltfpack] if args.gltfpack.endswith(".js") else [args.gltfpack]
    elif shutil.which("gltfpack"):
        gltfpack = ["gltfpack"]
    with tempfile.TemporaryDirectory() as scratch:
        bench_instancing(args.instances, gltfpack, Path(scratch))


if __name__ == "__main__":
    main()
