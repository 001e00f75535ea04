"""Object-model costs other areas pay, against scipy where it does the same thing.

Run: python benchmarks/bench_model.py   (prints a Markdown table; about a minute).
Times are CPU seconds of this process (best of a few runs), so a busy machine
distorts them less than wall time.

- building nodes (what every reader and importer pays per node),
- validate() on a 100,000-node scene,
- universe-coordinate text: parse and shortest-exact printing,
- RPath sampling: hwtool.model.animation.value_array vs scipy Slerp,
- matrix -> gen_ori decomposition vs scipy Rotation.from_matrix (+ scale/translation by numpy).
"""

from __future__ import annotations

import platform
import time

import numpy as np


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        start = time.process_time()
        fn()
        times.append(time.process_time() - start)
    return min(times)


def main() -> None:
    import scipy
    from scipy.spatial.transform import Rotation, Slerp

    from hwtool.model import GenOri, Geom, Group, HRoot, RPath, Scene, quat
    from hwtool.model.animation import value_array
    from hwtool.model.ucoord import format_length_auto, parse_length
    from hwtool.model.validate import validate

    rows = []
    n = 100_000
    t_group = best(lambda: [Group() for _ in range(n)])
    rows.append(("Group() x 100k", t_group, None, "-"))
    t_geom = best(lambda: [Geom(color=(0.5, 0.5, 0.5), opacity=0.5) for _ in range(n)])
    rows.append(("Geom(color, opacity) x 100k", t_geom, None, "-"))

    scene = Scene([HRoot(children=[Group(children=[Geom() for _ in range(9)]) for _ in range(n // 10)])])
    t_val = best(lambda: validate(scene), repeat=2)
    rows.append(("validate() 100,001 nodes", t_val, None, "-"))

    texts = [f"{k * 1.25e3 + 0.5} ly" for k in range(10_000)]
    t_parse = best(lambda: [parse_length(s) for s in texts])
    raws = [parse_length(s) for s in texts]
    t_fmt = best(lambda: [format_length_auto(r) for r in raws], repeat=1)
    rows.append(("parse_length x 10k", t_parse, None, "-"))
    rows.append(("format_length_auto x 10k (6 units each)", t_fmt, None, "-"))

    rng = np.random.default_rng(1)
    keys = [quat.normalize(tuple(rng.normal(size=4))) for _ in range(33)]
    knots = np.linspace(0.0, 1.0, len(keys))
    op = RPath(points=[(float(k), *q) for k, q in zip(knots, keys)])
    alphas = rng.random(1_000_000)
    t_ours = best(lambda: value_array(op, alphas))
    stored = np.asarray(op.points)[:, 1:]
    peer = Slerp(knots, Rotation.from_quat(stored))
    t_peer = best(lambda: peer(alphas))
    ours, theirs = value_array(op, alphas[:1000]), peer(alphas[:1000]).as_quat()
    agree = np.abs(np.abs(np.sum(ours * theirs, axis=1)) - 1).max()
    rows.append(("RPath value_array, 33 keys, 1M alphas", t_ours, t_peer,
                 f"scipy Slerp (agree to 1 - abs(q.q') <= {agree:.1e})"))

    mats = [GenOri((1.0, 2.0, 3.0), quat.normalize(tuple(rng.normal(size=4))), 2.5).to_matrix()
            for _ in range(10_000)]
    t_dec = best(lambda: [GenOri.from_matrix(m) for m in mats])
    stack = np.stack(mats)

    def scipy_decompose():
        a = stack[:, :3, :3]
        s = np.linalg.norm(a, axis=1).mean(axis=1)
        Rotation.from_matrix(a / s[:, None, None])
        return stack[:, :3, 3], s

    t_dec_peer = best(scipy_decompose)
    rows.append(("GenOri.from_matrix x 10k (per matrix, with checks)", t_dec, t_dec_peer,
                 "scipy Rotation.from_matrix, batched, no checks"))

    print(f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}")
    print("| measurement | hwtool s | peer s | ratio hwtool/peer | peer |")
    print("|---|---|---|---|---|")
    for name, ours, theirs, what in rows:
        ratio = f"{ours / theirs:.2f}" if theirs else "-"
        peer_s = f"{theirs:.4f}" if theirs else "-"
        print(f"| {name} | {ours:.4f} | {peer_s} | {ratio} | {what} |")


if __name__ == "__main__":
    main()
