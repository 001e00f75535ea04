"""Ahead-of-time compiled codec kernels: the same numba code without numba's start-up.

Why: a fresh process pays about 0.6 s before its first cached numba kernel runs
(numba builds its lowering registries, which imports scipy through numba's BLAS
check, then links every cached kernel), and a pipeline converting thousands of
small assets pays it per file.  `pip install` therefore compiles the codec's
entry kernels once more with numba's own AOT compiler (`numba.pycc`) into the
optional extension module ``hwtool.compress._aot`` (see setup.py).

- `entry` marks a kernel that Python code calls (it must not be called from
  other kernels: numba cannot call the wrapper).  The wrapper runs the compiled
  twin when the argument types match a compiled signature exactly, and the
  numba dispatcher otherwise: when the extension is missing, when an argument
  type was never compiled (a read-only array is copied when only a twin for
  writable ones exists), or
  when the kernel sources changed since the build
  (the extension's `manifest()` holds their digest, so an edited kernel is
  never run stale).  ``HWTOOL_NO_AOT=1`` in the environment turns the
  compiled twins off (benchmarks, debugging).
- `njit` defers numba itself (0.2 s of imports) until a kernel has no twin.
- The signatures compiled are the ones a workload of real calls produces
  (`_exercise`: every buffer type and attribute combination through
  `encode_mesh` and `decode_bytes`), so the list never needs writing by hand.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import threading
import zlib
from pathlib import Path

import numpy as np

EXTENSION = "_aot"
_ENTRIES: dict[str, "Entry"] = {}
_LAZY: list["LazyKernel"] = []
_loaded: dict | None = None


def njit(*args, **options):
    """`numba.njit`, deferred: numba is imported only when a kernel runs through it."""
    if args and callable(args[0]):
        return LazyKernel(args[0], options)
    return lambda fn: LazyKernel(fn, options)


class LazyKernel:
    """A kernel whose numba dispatcher is made on first use.

    Making one makes them all, and puts the dispatchers in place of the lazy
    kernels in every hwtool module, so kernels compiled from then on call
    dispatchers, as numba requires."""

    def __init__(self, fn, options):
        self.py_func = fn
        self.options = options
        self.dispatcher = None
        _LAZY.append(self)

    def __call__(self, *args, **kwargs):
        if self.dispatcher is None:
            _materialize()
        return self.dispatcher(*args, **kwargs)

    def __getattr__(self, name):  # signatures, overloads, ... of the dispatcher
        if name.startswith("__") or name == "dispatcher":
            raise AttributeError(name)
        if self.dispatcher is None:
            _materialize()
        return getattr(self.dispatcher, name)


def _materialize() -> None:
    import sys

    import numba
    for lazy in _LAZY:
        if lazy.dispatcher is None:
            lazy.dispatcher = numba.njit(**lazy.options)(lazy.py_func)
    for module in list(sys.modules.values()):
        if getattr(module, "__name__", "").startswith("hwtool."):
            for name, value in list(vars(module).items()):
                if isinstance(value, LazyKernel):
                    setattr(module, name, value.dispatcher)


def entry(kernel):
    """Decorator (above ``@njit``): `kernel` with its ahead-of-time compiled twin."""
    wrapper = Entry(kernel)
    _ENTRIES[wrapper.key] = wrapper
    return wrapper


class Entry:
    """A numba dispatcher that prefers its compiled twins for matching argument types.

    Which twin a call goes to (and which arguments it copies) is decided once per
    argument signature and remembered under a key that is cheap to build: per array
    its dtype, ndim and flag bits (layout and writability among them), per other value
    its type.  Describing every argument as numba's type string on every call cost
    ~0.7 us an array, about 40,000 times in a baked 24_animation_pointer conversion."""

    def __init__(self, kernel):
        self.kernel = kernel
        self.py_func = kernel.py_func
        self.key = f"{kernel.py_func.__module__}.{kernel.py_func.__name__}"
        self._variants: dict[tuple, object] | None = None
        self._routes: dict[tuple, tuple | None] = {}
        functools.update_wrapper(self, kernel.py_func)

    def __call__(self, *args, **kwargs):
        if self._variants is None:
            self._variants = _variants(self.key)
        if self._variants and not kwargs:
            key = tuple([(a.dtype, a.ndim, a.flags.num) if isinstance(a, np.ndarray) else type(a) for a in args])
            route = self._routes.get(key, False)
            if route is False:
                route = self._routes[key] = self._route(args)
            if route is not None:
                native, copies = route
                if copies:
                    return native(*(np.array(a) if c else a for a, c in zip(args, copies)))
                return native(*args)
        return self.kernel(*args, **kwargs)

    def _route(self, args) -> tuple | None:
        """(twin, which arguments to copy or None) for these argument types; None: no twin."""
        types = tuple(_describe(a) for a in args)
        native = self._variants.get(types)
        if native is not None:
            return native, None
        for compiled, native in self._variants.items():  # a file's read-only buffer?
            fits = [_fits(c, t) for c, t in zip(compiled, types)] if len(compiled) == len(types) else [None]
            if None not in fits:
                return native, [f == "copy" for f in fits]
        return None


def _fits(compiled: str, actual: str) -> str | None:
    """How an argument of type `actual` can go to a twin compiled for `compiled`: as it is
    ("same": equal, or writable where read-only is wanted), as a writable copy ("copy":
    read-only where writable is wanted), or not at all (None)."""
    if compiled == actual:
        return "same"
    if actual.endswith("r]") and compiled == actual[:-2] + "]":
        return "copy"
    if compiled.endswith("r]") and actual == compiled[:-2] + "]":
        return "same"
    return None


_DTYPE_NAMES: dict = {}


def _dtype_name(dtype) -> str:
    """`dtype.name`, cached: numpy works it out in Python on every access (7 us)."""
    name = _DTYPE_NAMES.get(dtype)
    if name is None:
        name = _DTYPE_NAMES[dtype] = dtype.name
    return name


def _describe(value) -> str:
    """The numba type of an argument as `typeof` would give it, as a short string."""
    if isinstance(value, np.ndarray):
        flags = value.flags
        layout = "C" if flags.c_contiguous else "F" if flags.f_contiguous else "A"
        return f"{_dtype_name(value.dtype)}[{value.ndim}{layout}{'' if flags.writeable else 'r'}]"
    if isinstance(value, (bool, np.bool_)):
        return "bool"
    if isinstance(value, int):
        return "int64"
    if isinstance(value, float):
        return "float64"
    if isinstance(value, np.generic):
        return _dtype_name(value.dtype)
    return f"?{type(value).__name__}"


def _describe_type(t) -> str:
    """The same string for a numba type (used when recording)."""
    from numba import types
    if isinstance(t, types.Array):
        return f"{t.dtype}[{t.ndim}{t.layout}{'r' if not t.mutable else ''}]"
    return "bool" if t == types.boolean else str(t)


def _digest(sources: list[str]) -> str:
    """The kernel sources' fingerprint: their names, sizes and a CRC-32 of their bytes.  It only
    has to notice an edit, not resist a forgery, and zlib is loaded anyway: hashlib's OpenSSL
    took 3.3 ms of every process's start."""
    crc, size = 0, 0
    root = Path(__file__).resolve().parent.parent
    for rel in sources:
        data = (root / rel).read_bytes()
        crc = zlib.crc32(data, zlib.crc32(rel.encode(), crc))
        size += len(data)
    return f"crc32:{crc:08x}:{size}"


def _variants(key: str) -> dict[tuple, object]:
    """The twins of entry `key` by argument types ({} when none).  The extension is loaded once,
    under a lock: two threads calling their first kernels at once (the encoder's and the
    importers' frame halves, `threads.both`) once found it half-loaded, and the second one
    imported numba and compiled (0.4 s and 130 MB more for a baked conversion)."""
    global _loaded
    if _loaded is None:
        with _LOAD_LOCK:
            if _loaded is None:
                _loaded = _load_extension()
    return _loaded.get(key, {})


_LOAD_LOCK = threading.Lock()


def _load_extension() -> dict:
    """Entry key -> {argument types: twin} from the extension, if it exists and was built
    from the kernels' current sources."""
    if os.environ.get("HWTOOL_NO_AOT") == "1":
        return {}
    try:
        native = importlib.import_module(f"{__package__}.{EXTENSION}")
        manifest = json.loads(native.manifest())
        if manifest["digest"] == _digest(manifest["sources"]):
            return {k: {tuple(args): getattr(native, name) for name, args in v}
                    for k, v in manifest["entries"].items()}
    except (OSError, ValueError, KeyError, ImportError, AttributeError):
        pass
    return {}


def _exercise() -> None:
    """Real calls of every entry kernel (the signatures to compile): the codec's,
    the glTF posing's and the animation resampler's."""
    from .decoder import decode_bytes
    from .encoder import encode_mesh
    rng = np.random.default_rng(1)
    pos = rng.random((40, 3))
    tri = np.array([[i, (i + 1) % 40, (i + 7) % 40] for i in range(40)], np.int64)
    nrm = pos - 0.5
    cases = [dict(triangles=tri), dict(triangles=tri, normals=nrm),
             dict(triangles=tri, normals=nrm, colors=rng.random((40, 3))),
             dict(triangles=tri, colors=rng.random((40, 4))),
             dict(triangles=tri, normals=nrm, texcoords=rng.random((40, 2)) * 3),
             dict(lines=tri[:, :2], normals=nrm), dict(points=np.arange(40), colors=rng.random((40, 3)))]
    side = 150  # > RETABLE_BLOCK sent vertices: tables re-chosen mid-stream
    u, w = (a.ravel() for a in np.meshgrid(np.arange(side), np.arange(side), indexing="ij"))
    grid = np.stack([u, w, 9 * np.sin(u / 7.0)], axis=1) / side
    idx = np.arange(side * side).reshape(side, side)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    quads = np.concatenate([np.stack([a, b, d], 1), np.stack([b, c, d], 1)])
    for bits in (16, 11):
        for case in cases:
            mesh = encode_mesh(pos, position_bits=bits, **case)
            decode_bytes(mesh.geometry.data, int(mesh.geometry.buffer_type))
        encode_mesh(grid, quads, normals=np.tile([0.0, 0.0, 1.0], (len(grid), 1)), position_bits=bits)
    from ..importers.gltf_mesh import Deform, pose_frames
    from ..importers.scenebuild_source import SourcePrimitive
    morph = Deform([nrm, nrm], [nrm, nrm])
    skin = Deform(joints=np.zeros((40, 4), np.int64), weights=np.ones((40, 4)))
    for count in (1, 20):
        for deform, weights, matrices in ((morph, np.full((count, 2), 0.5), None),
                                          (skin, None, np.tile(np.eye(4), (count, 2, 1, 1)))):
            for normals in (nrm, None):
                pose_frames(SourcePrimitive(positions=pos, normals=normals), deform, weights, matrices, count)
    from ..importers.scenebuild_tracks import linearize
    t = np.linspace(0, 1, 50)
    for kind in ({}, {"rotation": True}, {"relative": True}):
        linearize(t, np.stack([np.sin(3 * t)] * 4, axis=1) + 1.5, 0.01, **kind)


def build(output_dir: str) -> None:
    """Compile every entry kernel's exercised signatures, and the manifest saying which
    is which, into the extension `output_dir`/_aot (setup.py).  The exercise runs through
    numba whatever extension is installed: calls served by a still-valid earlier build
    record no signature, and a rebuild with unchanged kernels compiled an empty one."""
    from numba.pycc import CC
    from numba.pycc import compiler as pycc_compiler
    global _loaded
    _loaded = {}
    for wrapper in _ENTRIES.values():
        wrapper._variants = None
    _exercise()
    cc = CC(EXTENSION)
    cc.output_dir = output_dir
    cc.target_cpu = "host"
    entries = {}
    for key, wrapper in sorted(_ENTRIES.items()):
        kernel = wrapper.kernel
        names = []
        for i, argtypes in enumerate(kernel.signatures):
            name = f"{key.replace('.', '_')}__{i}"
            cc.export(name, kernel.overloads[argtypes].signature)(kernel.py_func)
            names.append([name, [_describe_type(t) for t in argtypes]])
        entries[key] = names
    # every codec module (kernels call plain functions written for numba in any of
    # them) and every other module that holds a kernel
    root = Path(__file__).resolve().parent.parent
    files = set(Path(__file__).resolve().parent.glob("*.py"))
    files |= {Path(importlib.import_module(k.py_func.__module__).__file__).resolve() for k in _LAZY}
    sources = sorted(str(p.relative_to(root)) for p in files)
    manifest = json.dumps({"digest": _digest(sources), "sources": sources, "entries": entries})
    namespace: dict = {}
    exec(f"def manifest():\n    return {manifest!r}", namespace)
    cc.export("manifest", "unicode_type()")(namespace["manifest"])
    # the twins release the GIL as their JIT kernels do (nogil=True; pycc's own flags leave
    # it held), so frames encode on threads (encoder.encode_frames)
    flags = pycc_compiler.Flags
    pycc_compiler.Flags = lambda: _released(flags())
    try:
        cc.compile()
    finally:
        pycc_compiler.Flags = flags


def _released(flags):
    flags.release_gil = True
    return flags
