"""The USD crate guard's cost (`hwtool.importers.usd_stage.CrateGuard`), for BENCHMARKS.md.

Run once per source tree, so an older checkout can be measured beside this one:

    python benchmarks/bench_usd_probe.py [--tree /path/to/hwtool/checkout] [--repeat 5]

1. `python -m hwtool -q convert F -o /tmp/x.hwb` wall time (a fresh process per run).
2. In a warm process (pxr imported): `usd.read` of bytes read for the first time (the guard's
   memo cleared before every run), of the same bytes again (memo kept), and with the guard off.

Best of `--repeat`; prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FILES = ["tinyusdz/models/translated-cube.usdc", "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz",
         "tinyusdz/models/texture-cat-plane.usdz"]

IN_PROCESS = r"""
import json, sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from hwtool.diagnostics import Diagnostics
from hwtool.importers import usd, usd_stage
from hwtool.options import ConvertOptions
repeat, path = int(sys.argv[2]), Path(sys.argv[3])
memo = getattr(usd_stage, "_safe_digests", {})
entry = getattr(usd_stage, "read", usd.read)

def best(fn, before=lambda: None):
    times = []
    for _ in range(repeat):
        before()
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)

read = lambda: entry(path, ConvertOptions(), Diagnostics(echo=False))
read()
first = best(read, memo.clear)
again = best(read)
usd_stage.needs_probe = lambda p: False
off = best(read)
print(json.dumps({"first": first, "again": again, "off": off}))
"""


def cli_wall(tree: Path, path: Path, repeat: int, out: Path) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hwtool", "-q", "convert", str(path), "-o", str(out)],
                       cwd=tree, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tree", type=Path, default=Path(__file__).resolve().parents[1])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    tree = args.tree.resolve()
    fixtures = Path(__file__).resolve().parents[1] / "fixtures" / "usd"
    print(f"\ntree {tree}\n")
    print("| file | bytes | convert wall s | usd.read first s | same bytes again s | guard off s |")
    print("|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "x.hwb"
        for name in FILES:
            path = fixtures / name
            wall = cli_wall(tree, path, args.repeat, out)
            run = subprocess.run([sys.executable, "-c", IN_PROCESS, str(tree), str(args.repeat), str(path)],
                                 check=True, capture_output=True, text=True)
            t = json.loads(run.stdout.strip().splitlines()[-1])
            print(f"| {Path(name).name} | {path.stat().st_size:,} | {wall:.3f} | {t['first']:.3f} | "
                  f"{t['again']:.3f} | {t['off']:.3f} |")


if __name__ == "__main__":
    main()
