"""`hwtool bin2text` / `text2bin` of real geometry: the command listings of the `.hwt` form.

The format benchmark's text scene shares one small stream (its listing is made once), so
this one measures the listing itself: each input is converted to `.hwb` first (in a temp
dir), then `bin2text` and `text2bin` run as processes (wall time, CPU time and peak RSS
from `/usr/bin/time`, median of --runs), and the round trip is checked byte for byte.
Inputs: Fox.glb (104 streams, ~180,000 commands) and the baked 24_animation_pointer
(893 frames, ~1.9 million commands), from ../shared/fixtures when present.

    python benchmarks/bench_listing.py [--runs 3]

No peer does this (it is hwtool's own text form); compare runs of this script.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GLTF = ROOT.parent / "shared" / "fixtures" / "gltf"
INPUTS = [GLTF / "khronos/Fox/glTF-Binary/Fox.glb",
          GLTF / "blender-io/24_animation_pointer/24_animation_pointer.gltf"]


def run(args: list[str]) -> tuple[float, float, float]:
    """(wall s, CPU s, peak RSS MiB) of `python -m hwtool ARGS`."""
    start = time.perf_counter()
    proc = subprocess.run(["/usr/bin/time", "-f", "%M %U %S", sys.executable, "-m", "hwtool", "-q", *args],
                          capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    rss, user, system = proc.stderr.strip().splitlines()[-1].split()
    return wall, float(user) + float(system), int(rss) / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    print("| input | .hwb / .hwt bytes | bin2text wall, CPU, peak RSS | text2bin wall, CPU, peak RSS |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="hwlisting-") as tmp:
        for src in INPUTS:
            if not src.exists():
                continue
            hwb, hwt, back = (Path(tmp) / f"{src.stem}{ext}" for ext in (".hwb", ".hwt", ".back.hwb"))
            run(["convert", str(src), "-o", str(hwb)])
            to_text = [run(["bin2text", str(hwb), "-o", str(hwt)]) for _ in range(args.runs)]
            to_bin = [run(["text2bin", str(hwt), "-o", str(back)]) for _ in range(args.runs)]
            if back.read_bytes() != hwb.read_bytes():
                raise SystemExit(f"{src.name}: text2bin did not give back the .hwb")
            cells = [f"{statistics.median(r[0] for r in rs):.2f} s, {statistics.median(r[1] for r in rs):.2f} s, "
                     f"{max(r[2] for r in rs):.0f} MiB" for rs in (to_text, to_bin)]
            print(f"| {src.name} | {hwb.stat().st_size:,} / {hwt.stat().st_size:,} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
