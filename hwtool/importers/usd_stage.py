"""Opening a USD stage safely: pxr's errors as one-line FormatErrors, its chatter as warnings.

pxr reports problems through Tf diagnostics: errors become `Tf.ErrorException`
when a Python-wrapped call fails, warnings are printed to stderr by Tf's
default delegate.  Neither is acceptable for a CLI with a one-line error
contract, so every pxr call the importer makes runs inside `pxr_diagnostics`,
which traps Tf diagnostics and turns warnings into `Diagnostics` warnings.

Composition may pull in other layers (sublayers, references, payloads).  After
the stage is opened every layer it used is checked: one outside the input's
folder is refused unless `options.allow_external` (CONTRACT.md, "Hostile and
broken input"); no network access is possible because only file paths resolve.

Files that may reach usd-core's crate reader, which segfaults on some corrupt
input, are opened in a child Python first (`CrateGuard`), started before the
importer imports pxr so the two run side by side.  Both read such files on one pxr work
thread (`CrateGuard.reading`), so that the child's verdict holds for the parent's read.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..diagnostics import Diagnostics
from ..errors import FormatError, HwError
from .usd_size import check_composed_size

if TYPE_CHECKING:
    import numpy as np

# pxr warnings about authoring style, not about what gets imported: kept as info
_BENIGN = ("MaterialBindingAPI", "has deprecated version")
_LOCATION = re.compile(r":(\d+):(\d+):\s*")
# pxr's texts name objects by memory address, which differs from run to run (CONTRACT.md,
# "Deterministic"): the stage's session layer in layer-stack names, anonymous layers, pointers
_SESSION_LAYER = re.compile(r",?@anon:0x[0-9a-fA-F]+:[^@]*-session\.usda@")
_ANONYMOUS_LAYER = re.compile(r"anon:0x[0-9a-fA-F]+:")
_INSTANTIATING = re.compile(r" \(instantiating stage on stage @[^)]*\)")
_ADDRESS = re.compile(r" ?<?\b0x[0-9a-fA-F]{9,}\b>?")   # 64-bit pointers; not 32-bit file offsets
_CYCLE = ("Cycle detected", "has cycles")


_VALUE_CLASSES: set[type] = set()   # the Python classes of every Sdf value type's values


def attr_value(attr, time=None):
    """An attribute's value at `time` (default: its default value), refusing corrupt ones.

    A corrupt file can store what is no attribute value at all: a value authored under a
    type name USD does not know reads back as `Sdf.UnregisteredValue`, a flipped crate bit
    can make an `int` attribute read back as a `ReferenceListOp`.  Either would escape later
    as a TypeError from int() or unpacking: refuse it here, at the attribute, with its path.
    A value of another *value* type than the schema declares (a `point3f` authored where
    `normal3f[]` is declared) is not refused here: the readers check shapes themselves.
    """
    from pxr import Sdf

    value = attr.Get() if time is None else attr.Get(time)
    if value is None:
        return None
    if not _VALUE_CLASSES:
        names = (getattr(Sdf.ValueTypeNames, n) for n in dir(Sdf.ValueTypeNames) if not n.startswith("_"))
        _VALUE_CLASSES.update(type(t.defaultValue) for t in names if isinstance(t, Sdf.ValueTypeName))
        _VALUE_CLASSES.discard(type(None))
    if type(value) not in _VALUE_CLASSES:
        raise FormatError(f"a value of type {type(value).__name__} where {attr.GetTypeName()} is expected",
                          code="HW-E-USD-TYPE", where=str(attr.GetPath()))
    return value


def attr_floats(attr, time, default, width: int = 1):
    """An attribute's value as a float (`width` 1) or a tuple of `width` floats; `default` when
    it has none. A corrupt crate can give a schema's float a value of another type (a Vec3f
    where focalLength or a material's opacity is expected): HW-E-USD-TYPE at the attribute, not
    a ValueError later."""
    import numpy as np

    value = attr_value(attr, time) if attr else None
    if value is None:
        return default
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.size != width:
        raise FormatError(f"a {type(value).__name__} value where {attr.GetTypeName()} is expected",
                          code="HW-E-USD-TYPE", where=str(attr.GetPath()))
    return float(arr[0]) if width == 1 else tuple(float(x) for x in arr)


def float_rows(value, width: int | None = None) -> np.ndarray | None:
    """A float array of rows of `width`, or None (no value, or a value of the wrong type, such
    as the `Sdf.UnregisteredValue` a corrupt type name reads back as)."""
    import numpy as np

    if value is None:
        return None
    try:
        with np.errstate(invalid="ignore", over="ignore"):  # corrupt values: checked downstream
            arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if width is not None:
        if width == 1 and arr.ndim == 1:
            arr = arr.reshape(-1, 1)
        if arr.size == 0 or arr.ndim != 2 or arr.shape[1] != width:
            return None
    return arr


MESSAGE_CHARS = 2000   # of one pxr diagnostic: a corrupt crate's listed 4,000,000 bad specs (158 MB)


def stable_text(text: str) -> str:
    """pxr's diagnostic text on one line and the same in every run: memory addresses removed.

    The session layer every stage has (`@anon:0x55d3...:f-session.usda@`) is dropped from
    layer-stack names, other anonymous layers keep their tag without the address, and a
    pointer (`<0x7f...>`) goes; paths, prim names and the message itself stay, so the text
    still says what the problem is.  At most MESSAGE_CHARS of it are kept.
    """
    text = " ".join(_capped(text).split())
    text = _INSTANTIATING.sub("", text)
    text = _SESSION_LAYER.sub("", text)
    text = _ANONYMOUS_LAYER.sub("anon:", text)
    return _ADDRESS.sub("", text)


def _capped(text: str) -> str:
    return text if len(text) <= MESSAGE_CHARS else text[:MESSAGE_CHARS] + " ..."


def tf_message(exc: BaseException) -> tuple[str, str | None]:
    """(first meaningful line of a Tf error, line:column if it names one)."""
    texts = []
    for arg in getattr(exc, "args", ()) or ():
        try:
            texts.append(_capped(str(getattr(arg, "commentary", arg))))
        except UnicodeDecodeError:  # pxr quotes the offending bytes, which may not be UTF-8
            texts.append("the file is not valid text or USD (bytes that are not UTF-8)")
    try:
        fallback = _capped(str(exc))
    except UnicodeDecodeError:
        fallback = "the file could not be read"
    text = next((t for t in texts if t.strip()), fallback).strip()
    if "' : '" in text:  # "Error in 'func' at line N in file F : 'message'"
        text = text.split("' : '", 1)[1].rstrip("'")
    text = stable_text(text)
    where = None
    match = _LOCATION.search(text)
    if match:
        where = f"{match.group(1)}:{match.group(2)}"
        text = text[match.end():]
    return text, where


@contextlib.contextmanager
def pxr_diagnostics(diag: Diagnostics, context: str = ""):
    """Trap Tf diagnostics: warnings -> `diag` warnings, Tf errors -> one-line FormatError.

    pxr composes and reads crate files on several threads, so what it posts differs between
    runs in order and, on a corrupt crate it then rejects, in number (usd-core 26.11 sometimes
    loses a few of the path warnings it defers while reading one).  So the warnings are
    reported deduplicated and sorted by text, and none when a Tf error rejects the file: the
    one-line error says what is wrong.  Composition cycles (an arc pxr ignored) get their own
    code, `HW-W-USD-CYCLE`.
    """
    from pxr import Tf

    with Tf.DiagnosticTrap() as trap:
        try:
            yield
        except Tf.ErrorException as exc:
            trap.Clear()
            message, where = tf_message(exc)
            raise FormatError(f"USD: {message}", code="HW-E-USD", where=where) from None
        finally:
            texts = set()
            for w in trap.GetWarnings():
                try:
                    commentary = str(w.commentary)
                except UnicodeDecodeError:  # pxr quotes corrupt names byte for byte
                    commentary = "a warning whose text is not UTF-8 (corrupt names in the file?)"
                texts.add(stable_text(commentary))
            trap.Clear()
            for text in sorted(texts):
                if any(p in text for p in _BENIGN):
                    diag.info("HW-I-USD", f"usd: {text}", where=context or None)
                elif any(p in text for p in _CYCLE):
                    diag.warn("HW-W-USD-CYCLE", "usd: composition cycle, the arc that closes it "
                              f"is ignored: {text}", where=context or None)
                else:
                    diag.warn("HW-W-USD", f"usd: {text}", where=context or None)


def read(path: Path, options, diag: Diagnostics):
    """The registry's USD reader: starts the crate guard's child before importing the importer.

    Importing `usd` imports pxr (about 0.2 s); the child's own interpreter start and pxr import
    run meanwhile on the other core, so the guard costs little wall time.
    """
    with CrateGuard(path, getattr(options, "limits", None)) as guard:
        from . import usd

        return usd.read(path, options, diag, guard=guard)


def open_stage(path: Path, options, diag: Diagnostics, guard: CrateGuard):
    """The composed stage of `path` (all payloads loaded), after the external-layer check.

    `guard` is the path's CrateGuard, whose verdict this waits for; the caller opens and reads
    the stage inside `guard.reading()`, as the guard's child did (`usd.read`).
    """
    from pxr import Usd

    path = Path(path)
    guard.wait()
    with pxr_diagnostics(diag), quiet_stderr(diag):
        layers = check_composed_size(path, options.limits)  # held: parsed once
        stage = Usd.Stage.Open(str(path), Usd.Stage.LoadAll)
        del layers
    if stage is None:
        raise FormatError("USD: the stage could not be opened", code="HW-E-USD")
    _check_layers(stage, path, options)
    guard.opened(stage)
    return stage


CRATE_MAGIC = b"PXR-USDC"
PROBE_TIMEOUT = 120.0  # seconds for the child to open the stage and read its values
MEMO_MAX_BYTES = 16 << 20  # larger files are probed every time (hashing them costs more)
_CRATE_REFERENCE = re.compile(rb"@[^@\n]*\.usd[cz]?(\[[^@\n]*\])?@", re.IGNORECASE)
_PROBE = """
import io, resource, sys
# a corrupt count can make pxr allocate without bound (10 GB and growing, seed-106 sweep:
# fixtures/fuzz/usd/crate_flip_bit_17205_unbounded_allocation.usdc): the address space is capped
soft, hard = resource.getrlimit(resource.RLIMIT_AS)
cap = int(sys.argv[6]) if hard == resource.RLIM_INFINITY else min(int(sys.argv[6]), hard)
resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
# a parent killed meanwhile (SIGKILL, a CI timeout) takes the child with it (Linux)
try:
    import ctypes, os, signal
    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    if os.getppid() != int(sys.argv[7]):  # the parent died before prctl
        sys.exit(0)
except (OSError, AttributeError):
    pass


def probe():
    if sys.argv[2]:
        sys.path.insert(0, sys.argv[2])
    try:
        from pxr import Usd, Work
    except ImportError:
        sys.exit(3)
    Work.SetConcurrencyLimit(1)  # as the parent reads (CrateGuard.reading)
    # the parent walks the layers' specs first (usd_size), and a corrupt crate can crash that walk
    # too (fixtures/fuzz/usd/usdz_word_2639_segfault_in_root_prims.usdz): so does the child
    sys.path.insert(0, sys.argv[3])
    from hwtool.errors import HwError
    from hwtool.importers.usd_size import check_composed_size
    from hwtool.options import Limits
    try:
        layers = check_composed_size(sys.argv[1], Limits(max_nodes=int(sys.argv[4]), max_depth=int(sys.argv[5])))
    except HwError:
        sys.exit(0)  # the parent's own walk refuses the file the same way, before opening the stage
    # boost.python prints (to sys.stderr) a string value it cannot convert and returns None
    sys.stderr = io.StringIO()
    stage = Usd.Stage.Open(sys.argv[1], Usd.Stage.LoadAll)
    # the importer then walks every prim and reads its values: so does the child, so that a
    # corrupt file usd-core aborts on while reading values aborts here
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
        for attr in prim.GetAttributes():
            attr.GetTimeSamples()
            attr.Get()
        for rel in prim.GetRelationships():
            rel.GetTargets()
    for layer in stage.GetUsedLayers():  # as _self_contained does
        layer.GetCompositionAssetDependencies()
    if "UnicodeDecodeError" in sys.stderr.getvalue():
        sys.exit(4)


try:
    probe()
except MemoryError:  # boost.python's translation of pxr's std::bad_alloc
    sys.exit(5)
"""
_HWTOOL_HOME = str(Path(__file__).resolve().parents[2])  # the child imports usd_size from here
_NO_PXR_WITHOUT_SITE = 3  # the child's exit code when `-S` left pxr unimportable
_VALUE_NOT_UTF8 = 4  # the child's exit code when a string value could not be decoded
_OUT_OF_MEMORY = 5  # the child's exit code when pxr ran out of its capped address space
PROBE_MEMORY = 3 << 30  # the child's address space: this, or PROBE_MEMORY_PER_BYTE x the file's size
PROBE_MEMORY_PER_BYTE = 64
_safe_digests: dict[str, bytes] = {}  # resolved path -> digest of bytes that opened cleanly


def needs_probe(path: Path) -> bool:
    """Whether opening `path` may reach usd-core's crate reader, which crashes the process on some
    corrupt files instead of raising: a crate file (by magic), a .usdz (its layers usually are),
    or a text layer that references .usd/.usdc/.usdz assets (sublayers, references, payloads)."""
    if path.suffix.lower() == ".usdz":
        return True
    try:
        with open(path, "rb") as f:
            head = f.read(len(CRATE_MAGIC))
            if head == CRATE_MAGIC:
                return not _bootstrap_refused(f, path.stat().st_size)
            tail = head
            while True:  # in 1 MiB chunks, overlapping by 4 KiB (asset paths are short)
                chunk = f.read(1 << 20)
                if not chunk:
                    return False
                text = tail + chunk
                if _CRATE_REFERENCE.search(text):
                    return True
                tail = text[-4096:]
    except OSError:
        return False  # the parent's own open reports it


CRATE_BOOTSTRAP_BYTES = 88  # ident[8], version[8], tocOffset int64, reserved int64[8]
_TOC_CHECK_SINCE = (26, 11)  # the oldest usd-core seen refusing a TOC offset past the end


def _bootstrap_refused(f, size: int) -> bool:
    """Whether the crate reader refuses the file in its bootstrap check, before reading anything
    else (crateFile.cpp `_ReadStructuralSections`: each later section only on a clean error mark):
    a file shorter than the bootstrap structure, or one whose table of contents lies past its end
    (truncated files; checked since `_TOC_CHECK_SINCE`).  Such files need no child."""
    if size < CRATE_BOOTSTRAP_BYTES:
        return True
    f.seek(16)
    toc_offset = int.from_bytes(f.read(8), "little", signed=True)
    return toc_offset >= size and _usd_core_version() >= _TOC_CHECK_SINCE


@functools.cache
def _usd_core_version() -> tuple[int, ...]:
    """usd-core's (major, minor) from its package metadata, without importing pxr; (0,) if unknown."""
    import importlib.metadata

    try:
        return tuple(int(part) for part in importlib.metadata.version("usd-core").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return (0,)


class CrateGuard:
    """Opens the stage in a child Python first; a child killed by a signal is a one-line error.

    The crate reader of usd-core segfaults on some corrupt files (fixtures/fuzz/usd/*segfault*);
    in-process, that kills hwtool with no message and no exit code the contract allows.  The
    child (a fresh `python -S`, never a fork of a process with pxr or numba threads) costs an
    interpreter start and a pxr import, about 0.2 s of CPU; it starts when the guard is made and
    is waited for only in `wait`, right before the parent's own open.  A child that fails
    normally (pxr raised) is left to the parent, which reports it properly.  Leaving the `with`
    block kills and reaps a child still running (no zombies).  The child walks the layers' specs
    first, as the parent's `usd_size.check_composed_size` will, under the same limits: that walk
    reaches the crate reader too, and is where a refused file stops in both.

    Bytes whose stage opened cleanly in the child and then in this process, using no layer
    outside the file, are remembered by digest: reading the same bytes again skips the child.
    """

    def __init__(self, path: Path, limits=None):
        from ..options import Limits

        path = Path(path)
        self.limits = limits or Limits()
        if path.suffix.lower() == ".usdz":
            _check_usdz(path)
        self.child = None
        self.key = self.digest = None
        self.crate = needs_probe(path)
        if not self.crate:
            return
        self.key, self.digest = _identity(path)
        if self.digest is not None and _safe_digests.get(self.key) == self.digest:
            return
        self.path = path
        self.deadline = time.monotonic() + PROBE_TIMEOUT
        self._spawn(["-S"])

    def _spawn(self, flags: list[str]) -> None:
        try:
            self.memory = max(PROBE_MEMORY, PROBE_MEMORY_PER_BYTE * self.path.stat().st_size)
            command = [sys.executable, *flags, "-c", _PROBE, str(self.path), _pxr_home(), _HWTOOL_HOME,
                       str(self.limits.max_nodes), str(self.limits.max_depth), str(self.memory), str(os.getpid())]
            self.child = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL)
        except OSError:  # no way to start a child: open in-process as before
            self.child = self.digest = None

    def __enter__(self) -> CrateGuard:
        return self

    def __exit__(self, *exc) -> bool:
        if self.child is not None and self.child.poll() is None:
            self.child.kill()
            self.child.wait()
        return False

    @contextlib.contextmanager
    def reading(self):
        """For a file that may reach the crate reader: pxr's parallel work (the reader's value
        unpacking, composition) on one thread while the block runs, the previous limit restored
        after.  On some corrupt crates the reader's course depends on how its threads interleave:
        with bit 17205 of translated-cube.usdc flipped
        (fixtures/fuzz/usd/crate_flip_bit_17205_unbounded_allocation.usdc) the child aborted 6-7
        times in 8 and once passed, after which the parent's uncapped open allocated 17 GB; on one
        thread it allocates until its cap every time (30 of 30).  The child reads on one thread
        too, so what it saw is what the parent's read will do."""
        if not self.crate:
            yield
            return
        from pxr import Work

        previous = Work.GetConcurrencyLimit()
        Work.SetConcurrencyLimit(1)
        try:
            yield
        finally:
            Work.SetConcurrencyLimit(previous)

    def wait(self) -> None:
        """The child's verdict: HW-E-USD-CRASH if a signal killed it, HW-E-USD-HANG past the bound."""
        if self.child is None:
            return
        try:
            code = self.child.wait(timeout=max(0.0, self.deadline - time.monotonic()))
            if code == _NO_PXR_WITHOUT_SITE:  # pxr needs site (a .pth?): the full start, once
                self._spawn([])
                code = self.child.wait(timeout=max(0.0, self.deadline - time.monotonic())) if self.child else 0
        except subprocess.TimeoutExpired:
            self.child.kill()
            self.child.wait()
            self.digest = None
            raise FormatError(f"USD: opening the stage did not finish in {PROBE_TIMEOUT:g} s",
                              code="HW-E-USD-HANG") from None
        if code == _OUT_OF_MEMORY:  # the parent's own open would allocate the same, without a cap
            self.digest = None
            raise FormatError(f"USD: reading the file needs more than {self.memory / (1 << 30):.1f} GiB of memory "
                              f"(a corrupt crate?)", code="HW-E-USD")
        if code == _VALUE_NOT_UTF8:  # the parent's reads would print and get None
            self.digest = None
            raise FormatError("USD: a string value in the file is not valid UTF-8 (a corrupt crate?)",
                              code="HW-E-USD")
        if code < 0:
            self.digest = None
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            raise FormatError(f"USD: usd-core crashed ({name}) reading the file; a corrupt crate file?",
                              code="HW-E-USD-CRASH")

    def opened(self, stage) -> None:
        """Remember the bytes as safe when the stage the parent opened lives wholly in the file."""
        if self.digest is None or self.child is None or self.child.returncode != 0:
            return
        if _self_contained(stage, self.key):
            if len(_safe_digests) >= 64:
                _safe_digests.pop(next(iter(_safe_digests)))
            _safe_digests[self.key] = self.digest


def _identity(path: Path) -> tuple[str, bytes | None]:
    """(resolved path, digest of the bytes) -- no digest for files too large to hash cheaply."""
    try:
        key = str(path.resolve())
        if path.stat().st_size > MEMO_MAX_BYTES:
            return key, None
        return key, hashlib.blake2b(path.read_bytes(), digest_size=20).digest()
    except OSError:
        return str(path), None


def _self_contained(stage, key: str) -> bool:
    """Whether every layer of the stage, and every asset those layers name, lies in file `key`."""
    for layer in stage.GetUsedLayers():
        if layer.anonymous:
            continue
        if (layer.realPath or "").split("[", 1)[0] != key:
            return False
        for asset in layer.GetCompositionAssetDependencies():
            if layer.ComputeAbsolutePath(asset).split("[", 1)[0] != key:
                return False
    return True


@functools.cache
def _pxr_home() -> str:
    """The folder pxr is imported from, for the child that skips site (`-S`), found without
    importing pxr; "" if not found (the child then fails normally, the parent reports it)."""
    spec = importlib.util.find_spec("pxr")
    locations = list(spec.submodule_search_locations or ()) if spec else []
    return str(Path(locations[0]).parent) if locations else ""


@contextlib.contextmanager
def quiet_stderr(diag: Diagnostics, only: re.Pattern | None = None):
    """Catch what pxr's C++ prints straight to file descriptor 2 (e.g. the crate reader's
    `failed call to posix_madvise`) and report it as one warning instead.

    `only`: catch just the lines it matches and write every other line back to fd 2 unchanged,
    in order, when the block ends -- for the importer's walk, during which hwtool's own
    warnings are echoed to the same descriptor (the crate reader reads values lazily there)."""
    import tempfile

    sys.stderr.flush()
    with tempfile.TemporaryFile() as sink:
        saved = os.dup(2)
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            passed = [ln for ln in text.splitlines(keepends=True) if only is not None and not only.search(ln)]
            if passed:
                sys.stderr.write("".join(passed))
                sys.stderr.flush()
    lines = [stable_text(ln) for ln in text.splitlines() if ln.strip() and (only is None or only.search(ln))]
    if lines:
        more = f" (and {len(lines) - 1} more line(s))" if len(lines) > 1 else ""
        diag.warn("HW-W-USD", f"usd: {lines[0][:300]}{more}")


# what usd-core's crate reader prints on fd 2 when a value it reads lazily is corrupt
CRATE_CHATTER = re.compile(r"^failed call to posix_madvise")


def _check_usdz(path: Path) -> None:
    """A .usdz must be a zip archive whose members match their CRC-32s.

    pxr's own message for garbage is obscure, and pxr never checks the CRCs: a flipped bit
    in a member's data reaches its crate reader, which then returned other face indices on
    each open of the same file (the robustness sweep, seed 98: BoxAnimated.usdz with bit 5397
    flipped), so the output was not deterministic."""
    import zipfile

    if not zipfile.is_zipfile(path):
        raise FormatError("USDZ: not a zip archive", code="HW-E-USD")
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except Exception as exc:  # noqa: BLE001 - zipfile's failures on a damaged archive are an open set
        # (BadZipFile, zlib.error, EOFError, OSError from a seek before the start, struct.error, ...)
        raise FormatError(f"USDZ: damaged zip archive ({type(exc).__name__}: {exc})", code="HW-E-USD") from None
    if bad is not None:
        raise FormatError(f"USDZ: member '{bad}' is damaged (its CRC-32 does not match)", code="HW-E-USD")


def _check_layers(stage, path: Path, options) -> None:
    if options.allow_external:
        return
    root = path.resolve().parent
    for layer in stage.GetUsedLayers():
        if layer.anonymous:
            continue
        real = layer.realPath
        if not real:
            continue
        package = real.split("[", 1)[0]  # "a.usdz[inner.usdc]" lives inside a.usdz
        try:
            inside = Path(package).resolve().is_relative_to(root)
        except OSError:
            inside = False
        if not inside:
            raise FormatError(f"USD layer '{real}' lies outside the input's folder "
                              "(use --allow-external)", code="HW-E-USD-EXTERNAL")


def stage_metadata(stage, diag: Diagnostics) -> dict:
    """metersPerUnit, upAxis, timeCodesPerSecond and the time range, checked."""
    from pxr import UsdGeom

    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not (mpu > 0) or mpu != mpu or mpu == float("inf"):
        diag.warn("HW-W-USD-UNITS", f"invalid metersPerUnit {mpu}; using 0.01 (USD's default)")
        mpu = 0.01
    up = str(UsdGeom.GetStageUpAxis(stage))
    if up not in ("Y", "Z", "X"):
        diag.warn("HW-W-USD-UPAXIS", f"invalid upAxis '{up}'; using Y (USD's fallback)")
        up = "Y"
    tcps = float(stage.GetTimeCodesPerSecond())
    if not (tcps > 0) or tcps == float("inf"):
        diag.warn("HW-W-USD-TIME", f"invalid timeCodesPerSecond {tcps}; using 24")
        tcps = 24.0
    start = stage.GetStartTimeCode() if stage.HasAuthoredMetadata("startTimeCode") else None
    end = stage.GetEndTimeCode() if stage.HasAuthoredMetadata("endTimeCode") else None
    if start is not None and end is not None and end < start:
        diag.warn("HW-W-USD-TIME", f"endTimeCode {end} is before startTimeCode {start}; "
                  "using the authored samples' range")
        start = end = None
    return {"meters_per_unit": mpu, "up_axis": up, "tcps": tcps, "start": start, "end": end}


def ensure_hw_error(exc: BaseException) -> HwError:
    """Map an unexpected pxr exception raised while reading to a one-line FormatError."""
    if isinstance(exc, HwError):
        return exc
    message, where = tf_message(exc)
    return FormatError(f"USD: {message}", code="HW-E-USD", where=where)
