"""The batch kernels of `encode_frames` (`_encode_half`: fields, table searches and layout of
many frames per call, a run's two halves on two threads) write the very bytes the frame-at-a-time path
writes, and the same bytes whether the halves run on threads or one after the other
(CONTRACT: determinism, whatever the number of cores)."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.compress import encoder, threads
from hwtool.compress.encoder import encode_frames


def _frames(count, n=60, seed=3):
    """`count` frames of a deforming open strip of triangles, with normals."""
    rng = np.random.default_rng(seed)
    base = rng.random((n, 3))
    tris = np.array([[i, i + 1, i + 2] if i % 2 == 0 else [i + 1, i, i + 2] for i in range(n - 2)])
    frames = [base + 0.2 * np.sin(base[:, [2, 0, 1]] * 4 + 0.3 * k) for k in range(count)]
    normals = [np.cos(p * 2 + 0.1 * k) + 0.02 for k, p in enumerate(frames)]
    return frames, tris, normals, rng


def _streams(meshes):
    return [(m.geometry.data, m.geometry.data_present, m.center.tobytes(), m.scale) for m in meshes]


def _one_at_a_time(monkeypatch):
    """The frame-at-a-time path for every run (what streams of several blocks take)."""
    monkeypatch.setattr(encoder._Run, "batched", property(lambda self: False))


CASES = {
    "normals": lambda tris, rng, n: {"triangles": tris},
    "rgb": lambda tris, rng, n: {"triangles": tris, "colors": rng.random((n, 3))},
    "rgba": lambda tris, rng, n: {"triangles": tris, "colors": rng.random((n, 4))},
    "uv": lambda tris, rng, n: {"triangles": tris, "texcoords": rng.random((n, 2)) * 2 - 1},
    "lines": lambda tris, rng, n: {"lines": tris[:, :2]},
    "points": lambda tris, rng, n: {"points": np.arange(n)},
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("with_normals", [True, False])
def test_batches_write_the_bytes_of_one_frame_at_a_time(monkeypatch, case, with_normals):
    # more frames than a batch: several batches, odd halves, seeds carried across them
    frames, tris, normals, rng = _frames(encoder.FRAME_BATCH + 7)
    kw = CASES[case](tris, rng, len(frames[0]))
    kw["walk_positions"] = frames[0] if "triangles" in kw else None
    kw["normals"] = normals if with_normals else None
    for bits in (16, 9):
        batched = encode_frames(frames, position_bits=bits, normal_bits=5, **kw)
        with monkeypatch.context() as m:
            _one_at_a_time(m)
            single = encode_frames(frames, position_bits=bits, normal_bits=5, **kw)
        assert _streams(batched) == _streams(single)
        assert [b.stats for b in batched] == [
            {**s.stats, "timings_ms": b.stats["timings_ms"]} for b, s in zip(batched, single)]


def test_threads_do_not_change_the_bytes(monkeypatch):
    frames, tris, normals, _ = _frames(2 * encoder.FRAME_BATCH + 3, n=200)
    used = []
    real = threads.worker

    def worker():
        used.append(1)
        return real()

    with monkeypatch.context() as m:
        m.setattr(threads, "core_free", lambda: True)      # whatever the machine's load
        m.setattr(threads, "worker", worker)
        threaded = encode_frames(frames, tris, normals=normals, walk_positions=frames[0])
    assert used                             # the second half went to the worker thread
    calls = []

    def serial(fn, items):
        calls.append(len(items))
        return [fn(item) for item in items]

    monkeypatch.setattr(threads, "both", serial)
    alone = encode_frames(frames, tris, normals=normals, walk_positions=frames[0])
    assert calls and max(calls) == 2        # the run was cut in halves
    assert _streams(threaded) == _streams(alone)


def test_batch_errors_name_the_bad_array():
    frames, tris, normals, _ = _frames(encoder.FRAME_BATCH + 3)
    bad = [n.copy() for n in normals]
    bad[encoder.FRAME_BATCH + 1][4, 1] = np.inf
    with pytest.raises(encoder.EncodeError, match="normals contain NaN or infinity") as err:
        encode_frames(frames, tris, normals=bad, walk_positions=frames[0])
    assert err.value.code == "HW-E-ENCODE-VALUE"
    frames[5][0, 0] = np.nan
    with pytest.raises(encoder.EncodeError, match="positions contain NaN or infinity"):
        encode_frames(frames, tris, normals=normals, walk_positions=frames[0])


def _encode_in_child(queue):
    frames, tris, normals, _ = _frames(20)
    meshes = encode_frames(frames, tris, normals=normals, walk_positions=frames[0])
    queue.put(_streams(meshes))


def test_a_forked_child_gets_its_own_worker_thread(monkeypatch):
    """After the parent used its worker thread, a forked child's batches still finish (the
    parent's thread does not exist in the child) and write the same bytes."""
    import multiprocessing
    monkeypatch.setattr(threads, "core_free", lambda: True)
    frames, tris, normals, _ = _frames(20)
    parent = _streams(encode_frames(frames, tris, normals=normals, walk_positions=frames[0]))
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_encode_in_child, args=(queue,))
    child.start()
    try:
        assert queue.get(timeout=60) == parent
    finally:
        child.join(timeout=10)
        if child.is_alive():
            child.kill()


def test_layout_needs_no_zeroed_buffer(monkeypatch):
    """`layout._put` writes whole bytes after the bit position (the buffers are np.empty):
    every stream's layout into a buffer of 0xFF bytes equals the one into zeros."""
    from hwtool.compress import layout
    captured = []
    real = layout._emit
    monkeypatch.setattr(layout, "_emit", lambda *args: captured.append(args) or real(*args))
    _one_at_a_time(monkeypatch)
    frames, tris, normals, rng = _frames(2)
    for case in sorted(CASES):
        kw = CASES[case](tris, rng, len(frames[0]))
        for bits in (16, 9):
            encode_frames(frames, normals=normals, position_bits=bits, **kw)
    many = rng.random((40000, 3))       # more than RETABLE_BLOCK sent vertices: tables mid-stream
    encode_frames([many], points=np.arange(len(many)), colors=rng.random((len(many), 3)))
    assert len(captured) > 24
    for args in captured:
        zero, junk = np.zeros_like(args[0]), np.full_like(args[0], 0xFF)
        bits = real(zero, *args[1:])
        assert real(junk, *args[1:]) == bits and bits % 64 == 0
        assert junk[:bits // 8].tobytes() == zero[:bits // 8].tobytes()
