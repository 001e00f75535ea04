"""Benchmarks of the .hwb/.hwt formats, with peers measured in the same run.

    python benchmarks/bench_formats.py [--nodes 100000] [--repeat 3]

1. `.hwb` write (`to_bytes`) and read (`from_bytes`) of a scene of ~100,000
   nodes (10,000 animated groups, each a PPath and 8 Geoms sharing a small
   Java 3D stream), best of N, wall and CPU time.  Peers: `pickle` of the same
   Scene (the floor for Python objects) and OpenUSD's crate format (usd-core:
   a stage of as many Xform prims with a translate op, Export to .usdc, then
   Open and traverse).
2. `.hwt` write and parse of the same kind of scene with a tenth of the nodes
   (no target; for scale: the geometry command listings make the text ~100x
   the binary size).
3. Cold start: wall time of `hwtool inspect` on a small file in a fresh
   process (median of N), next to `python -c pass` and a fresh process that
   opens a small .usda with pxr.

Prints a Markdown section for BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def timed(fn, repeat: int):
    """(best wall seconds, CPU seconds of that run, result)."""
    best = None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        w, c = time.perf_counter() - w0, time.process_time() - c0
        if best is None or w < best[0]:
            best = (w, c, result)
    return best


def build_scene(nodes: int):
    from hwtool.compress.cgfile import read_cg
    from hwtool.model import Geom, GenOri, Group, HRoot, PPath, Scene
    cg = read_cg(ROOT / "fixtures" / "cg" / "tetra_normals.cg").objects[0]
    groups = []
    for i in range(max(1, nodes // 10)):
        kids = [Geom(name=f"g{i}_{j}", transform=GenOri(translation=(float(i), float(j), 0.0)), geometry=cg)
                for j in range(8)]
        kids.insert(0, PPath(points=[(0, 0, 0, 0), (1, 1, 1, 1)], forward_time=2.0))
        groups.append(Group(name=f"group{i}", children=kids))
    return Scene([HRoot(name="bench", children=groups)])


def count_nodes(scene) -> int:
    n, stack = 0, list(scene.roots)
    while stack:
        node = stack.pop()
        n += 1
        stack.extend(getattr(node, "children", []))
    return n


def usd_peer(nodes: int, repeat: int, tmp: Path):
    from pxr import Gf, Usd, UsdGeom
    path = tmp / "peer.usdc"

    def write():
        stage = Usd.Stage.CreateInMemory()
        UsdGeom.Xform.Define(stage, "/bench")
        for i in range(max(1, nodes // 10)):
            g = f"/bench/group{i}"
            UsdGeom.Xform.Define(stage, g)
            for j in range(9):
                x = UsdGeom.Xform.Define(stage, f"{g}/n{j}")
                x.AddTranslateOp().Set(Gf.Vec3d(i, j, 0))
        stage.GetRootLayer().Export(str(path))
        return path.stat().st_size

    def read():
        stage = Usd.Stage.Open(str(path))
        return sum(1 for _ in stage.Traverse())

    w = timed(write, repeat)
    r = timed(read, repeat)
    return w, r


def cold_start(argv: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nodes", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from hwtool.binary.reader import from_bytes
    from hwtool.binary.writer import to_bytes
    from hwtool.text.parser import from_text
    from hwtool.text.writer import to_text

    scene = build_scene(args.nodes)
    n = count_nodes(scene)
    w_hwb = timed(lambda: to_bytes(scene), args.repeat)
    data = w_hwb[2]
    r_hwb = timed(lambda: from_bytes(data), args.repeat)
    assert to_bytes(r_hwb[2]) == data
    from hwtool.cli.inspect import geometry_stats
    geometry_stats(r_hwb[2])  # warm: numba's import and kernel cache load are not the walk
    stats = timed(lambda: geometry_stats(r_hwb[2]), 1)
    w_pkl = timed(lambda: pickle.dumps(scene, protocol=pickle.HIGHEST_PROTOCOL), args.repeat)
    r_pkl = timed(lambda: pickle.loads(w_pkl[2]), args.repeat)
    text_scene = build_scene(args.nodes // 10)  # the listing makes .hwt ~100x larger than .hwb
    n_text = count_nodes(text_scene)
    w_hwt = timed(lambda: to_text(text_scene), 1)
    r_hwt = timed(lambda: from_text(w_hwt[2]), 1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        w_usd, r_usd = usd_peer(args.nodes, args.repeat, tmp)
        usda = tmp / "small.usda"
        usda.write_text('#usda 1.0\ndef Xform "a" {\n  def Mesh "m" {\n'
                        '    point3f[] points = [(0,0,0),(1,0,0),(0,1,0)]\n'
                        '    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0,1,2]\n  }\n}\n')
        small = ROOT / "fixtures" / "scenes" / "large_universe.hwb"
        hwtool = [sys.executable, "-m", "hwtool"]
        cs = {
            "python -c pass": cold_start([sys.executable, "-c", "pass"], 7),
            "hwtool inspect large_universe.hwb": cold_start(hwtool + ["inspect", str(small)], 7),
            "hwtool inspect --json (decodes geometry)": cold_start(hwtool + ["inspect", "--json", str(small)], 7),
            "python: pxr Usd.Stage.Open(small.usda)": cold_start(
                [sys.executable, "-c", f"from pxr import Usd; Usd.Stage.Open({str(usda)!r})"], 7),
        }

    def row(name, t, extra=""):
        return f"| {name} | {t[0]:.3f} | {t[1]:.3f} | {extra} |"

    print("## Formats: .hwb/.hwt read and write, inspect cold start\n")
    print(f"Date {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; `python benchmarks/bench_formats.py`; "
          f"machine shared with other jobs (load average {open('/proc/loadavg').read().split()[0]} at the "
          f"end), so CPU time is the steadier number.  Scene: {n} nodes "
          f"({args.nodes // 10} groups of PPath + 8 Geoms), best of {args.repeat}.\n")
    print("| operation | wall s | CPU s | notes |")
    print("|---|---|---|---|")
    print(row(".hwb write (to_bytes)", w_hwb, f"{len(data) / 1e6:.1f} MB; target < 2 s"))
    print(row(".hwb read (from_bytes)", r_hwb, "target < 2 s"))
    print(row("peer: pickle.dumps", w_pkl, f"{len(w_pkl[2]) / 1e6:.1f} MB; ratio hwb/pickle {w_hwb[0] / w_pkl[0]:.1f}x"))
    print(row("peer: pickle.loads", r_pkl, f"ratio hwb/pickle {r_hwb[0] / r_pkl[0]:.1f}x"))
    print(row(f"peer: USD crate write ({n} Xform prims)", w_usd, f"{w_usd[2] / 1e6:.1f} MB; "
              f"ratio hwb/usd {w_hwb[0] / w_usd[0]:.2f}x"))
    print(row("peer: USD crate open + traverse", r_usd, f"ratio hwb/usd {r_hwb[0] / r_usd[0]:.2f}x"))
    print(row("inspect --stats walk (counts + bounds at t=0)", stats,
              f"{stats[2]['triangles']} triangles; decoder warm"))
    print(row(f".hwt write (to_text), {n_text} nodes", w_hwt,
              f"{len(w_hwt[2]) / 1e6:.1f} MB with command listings, one run"))
    print(row(f".hwt parse (from_text), {n_text} nodes", r_hwt, "one run"))
    print("\nCold start, fresh process, median of 7 (wall s):\n")
    print("| command | wall s |")
    print("|---|---|")
    for name, t in cs.items():
        print(f"| {name} | {t:.3f} |")


if __name__ == "__main__":
    main()
