"""Compressed-geometry benchmark: hwtool vs Java 3D (peer harness) vs Draco (DracoPy), one run.

    python benchmarks/bench_codec.py [--meshes DIR] [--no-java] [--json OUT.json]

For every mesh of DIR (default ../shared/fixtures/meshes) plus trimesh's
icosphere(7), merged by position and given smooth per-vertex normals
(area-weighted, the same array for all three codecs), at 16-bit and 11-bit
positions with 6-bit normals: bits per triangle, vertex commands and mesh-buffer
references per triangle (hwtool, Java 3D), Draco's bits per triangle
(compression level 7, 10-bit normals), and on the icosphere the encode and
decode throughput in triangles per second (in-process, best of 3 in CPU seconds) for hwtool
and DracoPy, plus the first call in a fresh process (with an empty numba cache,
so JIT compilation is included, and with the on-disk cache).  Prints a Markdown
table (the BENCHMARKS.md section) and optionally JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
SHARED = ROOT.parent / "shared"
JAVA3D = SHARED / "peers" / "java3d" / "run.sh"
SETTINGS = ((16, 6), (11, 6))


def load_meshes(folder: Path, ico: int = 7):
    import trimesh
    meshes = {}
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() not in (".ply", ".stl", ".obj", ".off"):
            continue
        m = trimesh.load(path, process=False, force="mesh")
        m.merge_vertices(merge_tex=True, merge_norm=True)
        m.remove_unreferenced_vertices()
        meshes[path.name] = m
    meshes["icosphere-7"] = trimesh.creation.icosphere(subdivisions=ico)
    out = {}
    for name, m in meshes.items():
        v = np.asarray(m.vertices, dtype=np.float64)
        f = np.asarray(m.faces, dtype=np.int64)
        f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
        out[name] = (v, f, smooth_normals(v, f))
    return out


def smooth_normals(v, f):
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    length = np.linalg.norm(n, axis=1)
    n[length == 0] = (0, 0, 1)
    length[length == 0] = 1
    return n / length[:, None]


def hwtool_size(v, f, n, pb, nb):
    from hwtool.compress.encoder import encode_mesh
    s = encode_mesh(v, f, normals=n, position_bits=pb, normal_bits=nb).stats
    return {"bits_per_tri": s["bits_per_primitive"], "vcmd_per_tri": s["vertex_commands_per_primitive"],
            "refs_per_tri": s["mesh_references_per_primitive"]}


def java3d_size(v, f, n, pb, nb, work: Path, name: str):
    obj = work / f"{name}.obj"
    if not obj.exists():
        with open(obj, "w") as out:
            out.writelines("v %.9g %.9g %.9g\n" % tuple(p) for p in v.tolist())
            out.writelines("vn %.7g %.7g %.7g\n" % tuple(p) for p in n.tolist())
            out.writelines(f"f {a}//{a} {b}//{b} {c}//{c}\n" for a, b, c in (f + 1).tolist())
    cg = work / f"{name}-{pb}.cg"
    r = subprocess.run(["bash", str(JAVA3D), "compress", str(obj), str(cg), "--pos-bits", str(pb),
                        "--normal-bits", str(nb), "--no-colors", "--no-raw"],
                       capture_output=True, text=True, timeout=1800)
    if r.returncode != 0:
        return {"error": r.stderr.strip()[-200:]}
    st = json.loads(r.stdout)["stream"]
    tris = len(f)
    return {"bits_per_tri": 8.0 * st["compressed_bytes"] / tris,
            "vcmd_per_tri": st["vertex_commands"] / tris,
            "refs_per_tri": st["mesh_buffer_references"] / tris}


def draco_size(v, f, n, pb):
    import DracoPy
    data = DracoPy.encode(v, f.astype(np.uint32), quantization_bits=pb, compression_level=7,
                          normals=n, normal_quantization_bits=10)
    return {"bits_per_tri": 8.0 * len(data) / len(f)}


def best_of(fn, repeat=3):
    """Best CPU time of `repeat` calls (the machine is shared: wall time measures the others)."""
    best = None
    for _ in range(repeat):
        t = time.process_time()
        fn()
        dt = time.process_time() - t
        best = dt if best is None else min(best, dt)
    return best


def throughput(v, f, n):
    import DracoPy
    from hwtool.compress.decoder import decode
    from hwtool.compress.encoder import encode_mesh, forget_walks
    tris = len(f)

    def encode():
        forget_walks()  # a repeated mesh would come from the walk cache: time the whole encode
        return encode_mesh(v, f, normals=n)
    geometry = encode_mesh(v, f, normals=n).geometry
    decode(geometry)
    draco = DracoPy.encode(v, f.astype(np.uint32), quantization_bits=16, compression_level=7,
                           normals=n, normal_quantization_bits=10)
    DracoPy.decode(draco)
    rows = {
        "hwtool_encode": best_of(encode),
        "hwtool_decode": best_of(lambda: decode(geometry)),
        "draco_encode": best_of(lambda: DracoPy.encode(v, f.astype(np.uint32), quantization_bits=16,
                                                       compression_level=7, normals=n,
                                                       normal_quantization_bits=10)),
        "draco_decode": best_of(lambda: DracoPy.decode(draco)),
    }
    return {k: tris / t for k, t in rows.items()}


FRESH = r"""
import time, sys, numpy as np, trimesh
sys.path.insert(0, {root!r})
m = trimesh.creation.icosphere(subdivisions=7)
v, f, n = np.asarray(m.vertices), np.asarray(m.faces), np.asarray(m.vertex_normals)
t = time.process_time()
from hwtool.compress.encoder import encode_mesh
g = encode_mesh(v, f, normals=n).geometry
t1 = time.process_time()
from hwtool.compress.decoder import decode
decode(g)
t2 = time.process_time()
print(t1 - t, t2 - t1)
"""


def first_call(empty_cache: bool, aot: bool = False):
    """A fresh process: the installed ahead-of-time kernels (`aot`), or numba's JIT
    with its on-disk cache, or with an empty cache (compilation included)."""
    env = dict(os.environ, HWTOOL_NO_AOT="0" if aot else "1")
    with tempfile.TemporaryDirectory() as cache:
        if empty_cache:
            env["NUMBA_CACHE_DIR"] = cache
        r = subprocess.run([sys.executable, "-c", FRESH.format(root=str(ROOT))], capture_output=True,
                           text=True, env=env, timeout=900)
    enc, dec = (float(x) for x in r.stdout.split())
    return {"encode_s": enc, "decode_s": dec}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--meshes", type=Path, default=SHARED / "fixtures" / "meshes")
    ap.add_argument("--no-java", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--ico", type=int, default=7, help="icosphere level (7 for the real run)")
    args = ap.parse_args()
    meshes = load_meshes(args.meshes, args.ico)
    java = not args.no_java and JAVA3D.exists()
    results = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               "machine": f"{os.cpu_count()} cores, Python {platform.python_version()}", "sizes": {}}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, (v, f, n) in meshes.items():
            for pb, nb in SETTINGS:
                row = {"triangles": len(f), "hwtool": hwtool_size(v, f, n, pb, nb),
                       "draco": draco_size(v, f, n, pb)}
                if java:
                    row["java3d"] = java3d_size(v, f, n, pb, nb, work, name.replace(".", "_"))
                results["sizes"][f"{name}@{pb}/{nb}"] = row
                print(name, pb, row, file=sys.stderr, flush=True)
    v, f, n = meshes["icosphere-7"]
    results["throughput_tris_per_s"] = throughput(v, f, n)
    results["first_call_empty_numba_cache"] = first_call(True)
    results["first_call_disk_cache"] = first_call(False)
    results["first_call_aot"] = first_call(False, aot=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    print(markdown(results))


def markdown(r) -> str:
    lines = [f"Run {r['date']} on {r['machine']} (shared machine, other jobs running).", "",
             "| mesh | tris | bits | hwtool bits/tri | Java 3D bits/tri | Draco bits/tri | "
             "hwtool vcmd/tri | Java 3D vcmd/tri | hwtool refs/tri | Java 3D refs/tri |",
             "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for key, row in r["sizes"].items():
        name, bits = key.split("@")
        j = row.get("java3d", {})
        fmt = lambda d, k, p=2: f"{d[k]:.{p}f}" if k in d else "-"
        lines.append(f"| {name} | {row['triangles']} | {bits} | {fmt(row['hwtool'], 'bits_per_tri')} | "
                     f"{fmt(j, 'bits_per_tri')} | {fmt(row['draco'], 'bits_per_tri')} | "
                     f"{fmt(row['hwtool'], 'vcmd_per_tri', 3)} | {fmt(j, 'vcmd_per_tri', 3)} | "
                     f"{fmt(row['hwtool'], 'refs_per_tri', 3)} | {fmt(j, 'refs_per_tri', 3)} |")
    t = r["throughput_tris_per_s"]
    lines += ["", "icosphere-7 (327,680 triangles, 16-bit positions, 6-bit normals; Draco 10-bit normals), "
              "in-process, best of 3, CPU seconds of this process:", "",
              "| | encode (tris/s) | decode (tris/s) |", "|---|---:|---:|",
              f"| hwtool | {t['hwtool_encode']:,.0f} | {t['hwtool_decode']:,.0f} |",
              f"| DracoPy level 7 | {t['draco_encode']:,.0f} | {t['draco_decode']:,.0f} |",
              f"| ratio hwtool/Draco | {t['hwtool_encode'] / t['draco_encode']:.2f} | "
              f"{t['hwtool_decode'] / t['draco_decode']:.2f} |", ""]
    a, b, c = r["first_call_empty_numba_cache"], r["first_call_disk_cache"], r["first_call_aot"]
    lines.append(f"First call in a fresh process (icosphere-7, CPU seconds, imports included): encode {a['encode_s']:.2f} s, decode "
                 f"{a['decode_s']:.2f} s with an empty numba cache (JIT compile included); encode "
                 f"{b['encode_s']:.2f} s, decode {b['decode_s']:.2f} s with the on-disk cache; encode "
                 f"{c['encode_s']:.2f} s, decode {c['decode_s']:.2f} s with the kernels compiled ahead of time "
                 f"at install.")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
