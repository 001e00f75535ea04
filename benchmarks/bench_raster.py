"""Rasterizer throughput: hwtool's software renderer beside Mesa llvmpipe, same triangles, same run.

    python benchmarks/bench_raster.py [--repeat 5]

Scenes (1024x768, lit, depth-tested, no culling in either renderer):
- sphere: a 1000 x 500 UV sphere, 1,000,000 triangles, mostly sub-pixel;
- terrain: a 708 x 708 height field, 1,000,000 triangles filling the view.
hwtool: `render()` from an evaluated Frame (vertex lighting, clipping,
rasterization, resolve), warm (numba kernels loaded), median of --repeat runs;
also 4 samples per pixel.  llvmpipe: moderngl on EGL, a Gouraud shader with the
same light, timed from buffer upload to the read-back of colour, median of
--repeat runs (and draw + read-back with buffers already uploaded).  The
coverage agreement of the two pictures is printed too.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "preview"))  # the llvmpipe peer shared with the tests

from hwtool.preview.camera import Camera, fit_bounds, look_rotation  # noqa: E402
from hwtool.preview.frame import Frame, LightSource, Mesh  # noqa: E402
from hwtool.preview.render import render  # noqa: E402

W, H = 1024, 768
LIGHT = (-0.5, -1.0, -0.7)


def uv_sphere(nu=1000, nv=500, r=50.0):
    u = np.linspace(0, 2 * np.pi, nu + 1)
    v = np.linspace(0, np.pi, nv + 1)
    uu, vv = np.meshgrid(u, v)
    p = np.stack([r * np.sin(vv) * np.cos(uu), r * np.cos(vv), r * np.sin(vv) * np.sin(uu)], -1).reshape(-1, 3)
    return p, _grid_triangles(nv, nu), p / r


def terrain(n=708, size=1000.0):
    xs = np.linspace(-size / 2, size / 2, n + 1)
    gx, gz = np.meshgrid(xs, xs)
    gy = 40 * np.sin(gx / 60.0) * np.cos(gz / 45.0) + 15 * np.sin((gx + gz) / 20.0)
    p = np.stack([gx, gy, gz], -1).reshape(-1, 3)
    t = _grid_triangles(n, n)
    from hwtool.preview.shading import vertex_normals
    return p, t, vertex_normals(p, t)


def _grid_triangles(rows, cols):
    idx = np.arange((rows + 1) * (cols + 1)).reshape(rows + 1, cols + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)]).astype(np.int32)


def _median_time(fn, repeat):
    """(median wall seconds, median CPU seconds of the whole process -- all threads, llvmpipe's too, result)."""
    walls, cpus = [], []
    for _ in range(repeat):
        start, cpu = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return (statistics.median(walls), statistics.median(cpus)), out


def bench(name, p, t, n, camera, repeat, peer):
    frame = Frame([Mesh(positions=p, triangles=t, normals=n, color=(0.8, 0.8, 0.8))])
    frame.environment.ambient = (0.1, 0.1, 0.1)
    frame.environment.lights = [LightSource("directional", direction=LIGHT)]
    start = time.perf_counter()
    render(frame, camera, W, H)
    first = time.perf_counter() - start
    ours, result = _median_time(lambda: render(frame, camera, W, H), repeat)
    ours4, _ = _median_time(lambda: render(frame, camera, W, H, samples=4), max(1, repeat // 2))
    row = {"scene": name, "triangles": len(t), "hwtool_first_s": first, "hwtool": ours, "hwtool_4spp": ours4}
    if peer is not None:
        kwargs = dict(normals=n, colors=np.full((len(p), 3), 0.8), light_dir=LIGHT, ambient=(0.1, 0.1, 0.1), lit=True)
        peer.render(p, t, camera, W, H, **kwargs)  # warm: shader compiled
        gl, (color, depth) = _median_time(lambda: peer.render(p, t, camera, W, H, **kwargs), repeat)
        draw = peer.prepared(p, t, camera, W, H, **kwargs)
        gl_draw, _ = _median_time(draw, repeat)
        row.update(llvmpipe=gl, llvmpipe_draw=gl_draw,
                   coverage_agreement=float(((result.depth < 1) == (depth < 1)).mean()))
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    try:
        from gl_peer import GLPeer, available
        renderer = available()
        peer = GLPeer() if renderer else None
    except ImportError:
        renderer, peer = None, None
    import os
    import numba
    print(f"# numba {numba.__version__}, {numba.get_num_threads()} threads; GL renderer: {renderer or 'absent'}; "
          f"load average {os.getloadavg()[0]:.1f}")
    rows = []
    p, t, n = uv_sphere()
    rows.append(bench("sphere", p, t, n, fit_bounds(p.min(0), p.max(0), aspect=W / H), args.repeat, peer))
    p, t, n = terrain()
    cam = Camera(eye=(0.0, 260.0, 620.0), rotation=look_rotation((0.0, -0.45, -1.0)), fov_y=60.0,
                 near=50.0, far=2000.0)
    rows.append(bench("terrain", p, t, n, cam, args.repeat, peer))
    print("| scene | triangles | hwtool first | hwtool warm, wall / CPU | hwtool 4 spp, wall / CPU | "
          "llvmpipe upload+draw+read, wall / CPU | llvmpipe draw+read, wall / CPU | wall ratio | CPU ratio | "
          "coverage agreement |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    fmt = "{0[0]:.3f} / {0[1]:.3f} s".format
    for r in rows:
        line = (f"| {r['scene']} | {r['triangles']:,} | {r['hwtool_first_s']:.3f} s | {fmt(r['hwtool'])} | "
                f"{fmt(r['hwtool_4spp'])} | ")
        if "llvmpipe" in r:
            gl = r["llvmpipe"]
            line += (f"{fmt(gl)} | {fmt(r['llvmpipe_draw'])} | {r['hwtool'][0] / gl[0]:.2f} | "
                     f"{r['hwtool'][1] / gl[1]:.2f} | {r['coverage_agreement']:.4%} |")
        else:
            line += "- | - | - | - | - |"
        print(line)
    if peer is not None:
        peer.release()


if __name__ == "__main__":
    main()
