"""The mesh buffer of a generalized mesh (spec 12.4; compressed-geometry.md section 10): which
sent vertices are pushed and which outputs are references, for any output sequence.

The walks (`meshbuilder`, `meshbuilder_greedy`) decide the order of the outputs; this
decides the rest from the known future of each vertex, so every walk, the repair pass
(`meshbuilder_repair`) and the line and point buffers (`sequence_buffer`) count sends
the same way.
"""

from __future__ import annotations

import numpy as np

from .aot import entry, njit

BUFFER_SIZE = 16
"""Mesh buffer entries (spec 12.4)."""

# Pass 2 pushes a vertex only when its next use is at most PUSH_REACH output vertices
# later: a push that waits longer rarely survives 16 newer pushes, and while it waits it
# pushes out vertices needed sooner.
PUSH_REACH = 55
NEVER = -(1 << 40)   # "not pushed yet"


def sequence_buffer(vertex: np.ndarray, n_vertices: int):
    """Push bits and references for any output sequence (line and point buffers too).

    Returns ``(is_ref, ref_index, push)`` as `build_mesh` does.
    """
    v = np.ascontiguousarray(vertex, dtype=np.int32)
    return assign_buffer(v, np.int32(n_vertices))


@njit(cache=True, nogil=True)
def _simulate(vertex, n, allow_push, is_ref, ref_index, push):
    pushed_at = np.full(n, NEVER, np.int64)
    npush = 0
    for i in range(vertex.shape[0]):
        v = vertex[i]
        age = npush - 1 - pushed_at[v]
        if pushed_at[v] != NEVER and age < BUFFER_SIZE:
            is_ref[i] = True
            ref_index[i] = age
            push[i] = False
        else:
            is_ref[i] = False
            ref_index[i] = 0
            push[i] = allow_push[i]
            if push[i]:
                pushed_at[v] = npush
                npush += 1


@entry
@njit(cache=True, nogil=True)
def assign_buffer(vertex, n):
    """Pass 2: push only vertices whose next use is then a buffer reference."""
    L = vertex.shape[0]
    nxt = np.full(L, -1, np.int64)
    last = np.full(n, -1, np.int64)
    for i in range(L - 1, -1, -1):
        nxt[i] = last[vertex[i]]
        last[vertex[i]] = i
    allow = (nxt >= 0) & (nxt - np.arange(L) <= PUSH_REACH)
    is_ref = np.zeros(L, np.bool_)
    ref_index = np.zeros(L, np.int32)
    push = np.zeros(L, np.bool_)
    for _ in range(6):
        _simulate(vertex, n, allow, is_ref, ref_index, push)
        changed = False
        for i in range(L):
            if push[i] and not is_ref[nxt[i]]:
                allow[i] = False
                changed = True
        if not changed:
            break
    _simulate(vertex, n, allow, is_ref, ref_index, push)
    return is_ref, ref_index, push
