"""Where `build_mesh`'s re-sent vertices come from (diagnostic; not a test).

A re-send is a VERTEX command for a vertex sent before (spec 12.4: a mesh buffer
reference never pushes, so a vertex comes back only by a re-send).  Per mesh, from the
final sequence (whichever walk `build_mesh` keeps): re-sends per triangle by how many
pushes came between the vertex's previous send and the re-send, split by whether that
previous send was pushed (a near miss of 16-29 pushes is what a better choice of push
bits could save; more than 100 is a band border), and by the vertex's valence (CAD
hubs).  docs/encoder.md "Known limits" (session 6) quotes its numbers.

    python benchmarks/resend_sources.py [mesh-name-part ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_codec import load_meshes  # noqa: E402

from hwtool.compress.meshbuilder import build_mesh  # noqa: E402

DISTANCE_BINS = (0, 16, 20, 30, 60, 100, 1 << 40)
VALENCE_BINS = ((0, 4), (5, 5), (6, 6), (7, 9), (10, 15), (16, 25), (26, 1 << 30))


def analyse(name, v, f):
    n, T = len(v), len(f)
    vertex, code, is_ref, _, push = build_mesh(np.ascontiguousarray(f, dtype=np.int32), n, v)
    pushes_before = np.concatenate([[0], np.cumsum(push)])
    last_send = np.full(n, -1, np.int64)
    pushed, unpushed = [], []
    for i in np.flatnonzero(~is_ref).tolist():
        x = vertex[i]
        j = last_send[x]
        if j >= 0:
            (pushed if push[j] else unpushed).append(pushes_before[i] - pushes_before[j + 1])
        last_send[x] = i
    resent = len(pushed) + len(unpushed)
    print(f"{name}: {T} triangles, vertex commands/tri {(~is_ref).sum() / T:.4f}, "
          f"re-sends/tri {resent / T:.4f}, restarts/tri {(code <= 1).sum() / T:.4f}")
    for label, gaps in (("previous send pushed", pushed), ("previous send not pushed", unpushed)):
        counts = np.histogram(np.array(gaps, np.int64), bins=DISTANCE_BINS)[0] / T
        cells = " ".join(f"{lo}-{hi - 1 if hi < 1 << 40 else ''}:{c:.4f}"
                         for lo, hi, c in zip(DISTANCE_BINS[:-1], DISTANCE_BINS[1:], counts))
        print(f"  {label:25s} {len(gaps) / T:.4f}/tri by pushes since that send: {cells}")
    valence = np.bincount(f.reshape(-1), minlength=n)
    extra = np.maximum(np.bincount(vertex[~is_ref], minlength=n) - 1, 0)
    for lo, hi in VALENCE_BINS:
        m = (valence >= lo) & (valence <= hi)
        if m.any():
            print(f"  valence {lo}-{hi if hi < 1 << 30 else '':2}: {m.sum():6d} vertices, re-sends "
                  f"{extra[m].sum() / T:.4f}/tri ({extra[m].sum() / m.sum():.2f} per vertex)")


def main(argv):
    for name, (v, f, _) in load_meshes(Path("/work/shared/fixtures/meshes")).items():
        if not argv or any(a in name for a in argv):
            analyse(name, v, f)


if __name__ == "__main__":
    main(sys.argv[1:])
