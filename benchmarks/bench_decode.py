#!/usr/bin/env python3
"""Decoder throughput: hwtool's compressed-geometry decoder against Draco's, same run.

    python benchmarks/bench_decode.py [--repeat 15]

Meshes: the 327,680-triangle icosphere (trimesh.creation.icosphere(7), smooth
vertex normals) encoded by hwtool at 16-bit positions / 6-bit normals, and the
Java 3D bunny goldens (fixtures/cg/bunny_p16n6.cg, bunny_p11n6.cg).  Draco
(DracoPy, compression level 7, 16-bit positions, 10-bit normals) decodes the same
icosphere.  Reported: best of N wall and CPU times in-process, triangles per second,
and the first call in a fresh process (numba start-up and cache load included).
The full codec comparison (sizes, encode speed, Java 3D) is benchmarks/bench_codec.py.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

FIRST_CALL = """
import time, sys
t0 = time.perf_counter()
sys.path.insert(0, {root!r})
from hwtool.compress.decoder import decode_bytes
data = open({path!r}, 'rb').read()
t1 = time.perf_counter()
decode_bytes(data)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def best_of(fn, repeat):
    wall = cpu = float("inf")
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w)
        cpu = min(cpu, time.process_time() - c)
    return wall, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    import DracoPy
    import numpy as np
    import trimesh

    from hwtool.compress.cgfile import parse_cg
    from hwtool.compress.decoder import decode
    from hwtool.compress.encoder import encode_mesh

    ico = trimesh.creation.icosphere(7)
    normals = np.asarray(ico.vertex_normals)
    cases = {"icosphere-7 (hwtool stream)": encode_mesh(ico.vertices, ico.faces, normals=normals).geometry}
    for name in ("bunny_p16n6", "bunny_p11n6"):
        cases[f"{name} (Java 3D stream)"] = parse_cg((ROOT / "fixtures" / "cg" / f"{name}.cg").read_bytes()).objects[0]
    rows = []
    for name, cg in cases.items():
        d = decode(cg)
        wall, cpu = best_of(lambda: decode(cg), args.repeat)
        rows.append((name, len(d.triangles), len(cg.data), wall, cpu))
    draco = DracoPy.encode(ico.vertices, ico.faces, quantization_bits=16, compression_level=7,
                           normals=normals, normal_quantization_bits=10)
    DracoPy.decode(draco)
    d_wall, d_cpu = best_of(lambda: DracoPy.decode(draco), args.repeat)
    tmp = ROOT / "benchmarks" / ".bench_decode_ico7.bin"
    tmp.write_bytes(cases["icosphere-7 (hwtool stream)"].data)
    try:
        out = subprocess.run([sys.executable, "-c", FIRST_CALL.format(root=str(ROOT), path=str(tmp))],
                             capture_output=True, text=True, check=True).stdout.split()
    finally:
        tmp.unlink()
    print(f"{'stream':34} {'triangles':>9} {'bytes':>9} {'wall ms':>8} {'cpu ms':>8} {'Mtri/s':>7}")
    for name, tris, size, wall, cpu in rows:
        print(f"{name:34} {tris:9d} {size:9d} {wall * 1e3:8.2f} {cpu * 1e3:8.2f} {tris / wall / 1e6:7.2f}")
    n = len(ico.faces)
    print(f"{'Draco decode icosphere-7 (lvl 7)':34} {n:9d} {len(draco):9d} {d_wall * 1e3:8.2f} {d_cpu * 1e3:8.2f} "
          f"{n / d_wall / 1e6:7.2f}")
    ratio = d_wall / rows[0][3]
    print(f"hwtool / Draco decode throughput on icosphere-7: {ratio:.2f}x (wall), {d_cpu / rows[0][4]:.2f}x (cpu)")
    print(f"fresh process: import {float(out[0]) * 1e3:.0f} ms, first decode (numba start-up + cached "
          f"kernel) {float(out[1]) * 1e3:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
