"""The ahead-of-time compiled codec kernels (hwtool/compress/aot.py): same results as
numba's JIT, never run when stale, chosen only for exactly matching argument types."""

import os

import numpy as np
import pytest

from hwtool.compress import aot, decode_kernel  # noqa: F401  (importing registers the entries)
from hwtool.compress.decoder import decode_bytes
from hwtool.compress.encoder import encode_mesh


def _jit_only(monkeypatch):
    monkeypatch.setattr(aot, "_loaded", {})
    for wrapper in aot._ENTRIES.values():
        monkeypatch.setattr(wrapper, "_variants", None)


def _fresh_native() -> bool:
    aot._variants("")  # loads the manifest once
    return bool(aot._loaded)


@pytest.mark.parametrize("value", [
    np.zeros((4, 3), np.int32), np.zeros((4, 3), np.float64)[:, :2], np.zeros((3, 4), order="F"),
    np.zeros(5, np.uint8), np.frombuffer(b"abcd", np.uint8), np.zeros(3, np.bool_),
    np.zeros((0, 3), np.int64), 3, 2.5, True, np.int32(7), np.float32(1.5), np.bool_(False)])
def test_describe_agrees_with_numba_typeof(value):
    from numba import typeof
    assert aot._describe(value) == aot._describe_type(typeof(value))


def test_required_in_ci():
    """CI builds the extension (`pip install -e .`); there it must be present and fresh."""
    if os.environ.get("HWTOOL_REQUIRE_AOT") != "1":
        pytest.skip("HWTOOL_REQUIRE_AOT not set (CI sets it)")
    assert _fresh_native(), "hwtool.compress._aot missing or stale after pip install"
    assert set(aot._ENTRIES) <= set(aot._loaded)


def test_threads_starting_their_first_kernels_together_both_get_the_twins(monkeypatch):
    """The extension loads once, under a lock: a second thread must not see it half-loaded
    (it then fell back to numba, 0.4 s and 130 MB more in a baked conversion)."""
    import threading
    import time

    loads = []

    def slow_load():
        loads.append(1)
        time.sleep(0.2)            # as importing the extension and hashing the sources take a while
        return {"k": {("int64",): "twin"}}

    monkeypatch.setattr(aot, "_loaded", None)
    monkeypatch.setattr(aot, "_load_extension", slow_load)
    start = threading.Barrier(4)
    seen = []

    def first_call():
        start.wait()
        seen.append(aot._variants("k"))

    workers = [threading.Thread(target=first_call) for _ in range(4)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert loads == [1] and seen == [{("int64",): "twin"}] * 4


def test_native_and_jit_give_identical_streams(monkeypatch):
    if not _fresh_native():
        pytest.skip("no fresh ahead-of-time build (pip install -e . makes one)")
    import trimesh
    sphere = trimesh.creation.icosphere(4)
    pos, tri = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    nrm = np.asarray(sphere.vertex_normals)
    native = encode_mesh(pos, tri, normals=nrm).geometry.data
    native_decoded = decode_bytes(native)
    _jit_only(monkeypatch)
    jit = encode_mesh(pos, tri, normals=nrm).geometry.data
    assert native == jit
    jit_decoded = decode_bytes(jit)
    np.testing.assert_array_equal(native_decoded.triangles, jit_decoded.triangles)
    np.testing.assert_array_equal(native_decoded.normals, jit_decoded.normals)


def test_stale_build_is_never_used(monkeypatch):
    if not _fresh_native():
        pytest.skip("no fresh ahead-of-time build (pip install -e . makes one)")
    monkeypatch.setattr(aot, "_digest", lambda sources: "edited since the build")
    _jit_only(monkeypatch)
    monkeypatch.setattr(aot, "_loaded", None)
    assert aot._variants("hwtool.compress.decode_kernel.decode_stream") == {}
    mesh = encode_mesh(np.eye(3), np.array([[0, 1, 2]]))  # the kernels still work, through numba
    assert decode_bytes(mesh.geometry.data).triangles.shape == (1, 3)


def test_unmatched_argument_types_fall_back_to_numba():
    wrapper = aot._ENTRIES["hwtool.compress.decode_kernel.unfold_normals"]
    from hwtool.compress.normals import normal_table
    codes = np.array([[0, 0, 0, 0], [1, 2, 3, 4]], np.int64)  # the decoder passes int32
    np.testing.assert_array_equal(wrapper(normal_table(), codes), wrapper.kernel(normal_table(), codes))


def test_variant_choice_exact_then_copy_then_numba():
    from numba import njit

    def total(a, b):
        return a.sum()

    wrapper = aot.Entry(njit(total))
    seen = []
    wrapper._variants = {("float64[1C]", "float64[1Cr]"): lambda a, b: seen.append(
        (a.flags.writeable, b.flags.writeable)) or -1.0}
    read_only = np.ones(3)
    read_only.flags.writeable = False
    assert wrapper(np.ones(3), read_only) == -1.0  # exact match: the compiled twin
    assert wrapper(read_only, read_only) == -1.0  # a writable copy only where the twin wants one
    assert seen == [(True, False), (True, False)]
    assert wrapper(np.ones(3, np.float32), read_only) == 3.0  # no twin for float32: numba
    assert wrapper(np.ones(3), np.ones(3)) == -1.0  # a writable array where read-only is wanted
    assert seen[-1] == (True, True)


def test_fresh_process_with_twins_never_imports_numba(tmp_path):
    """The point of the build: encode, decode and resample without numba's start-up."""
    if not _fresh_native():
        pytest.skip("no fresh ahead-of-time build (pip install -e . makes one)")
    import subprocess
    import sys
    script = (
        "import sys, numpy as np, trimesh\n"
        "from hwtool.compress.encoder import encode_mesh\n"
        "from hwtool.compress.decoder import decode_bytes\n"
        "from hwtool.importers.scenebuild_tracks import linearize\n"
        "s = trimesh.creation.icosphere(3)\n"
        "g = encode_mesh(np.asarray(s.vertices), np.asarray(s.faces), normals=np.asarray(s.vertex_normals)).geometry\n"
        "assert decode_bytes(g.data).triangles.shape == (len(s.faces), 3)\n"
        "linearize(np.linspace(0, 1, 9), np.ones((9, 3)), 0.01)\n"
        "print('numba' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
