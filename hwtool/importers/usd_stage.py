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
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

from ..diagnostics import Diagnostics
from ..errors import FormatError, HwError

# pxr warnings about authoring style, not about what gets imported: kept as info
_BENIGN = ("MaterialBindingAPI", "has deprecated version")
_LOCATION = re.compile(r":(\d+):(\d+):\s*")


def attr_value(attr, time=None):
    """An attribute's value at `time` (default: its default value), refusing corrupt ones.

    A value authored under a type name USD does not know reads back as
    `Sdf.UnregisteredValue` whatever the schema declares, and would escape
    later as a TypeError from int() or unpacking: refuse it here, at the
    attribute, with its path.
    """
    from pxr import Sdf

    value = attr.Get() if time is None else attr.Get(time)
    if isinstance(value, Sdf.UnregisteredValue):
        raise FormatError(f"a value of an unknown type where {attr.GetTypeName()} is expected",
                          code="HW-E-USD-TYPE", where=str(attr.GetPath()))
    return value


def tf_message(exc: BaseException) -> tuple[str, str | None]:
    """(first meaningful line of a Tf error, line:column if it names one)."""
    texts = []
    for arg in getattr(exc, "args", ()) or ():
        try:
            texts.append(str(getattr(arg, "commentary", arg)))
        except UnicodeDecodeError:  # pxr quotes the offending bytes, which may not be UTF-8
            texts.append("the file is not valid text or USD (bytes that are not UTF-8)")
    try:
        fallback = str(exc)
    except UnicodeDecodeError:
        fallback = "the file could not be read"
    text = next((t for t in texts if t.strip()), fallback).strip()
    if "' : '" in text:  # "Error in 'func' at line N in file F : 'message'"
        text = text.split("' : '", 1)[1].rstrip("'")
    text = " ".join(text.split())
    where = None
    match = _LOCATION.search(text)
    if match:
        where = f"{match.group(1)}:{match.group(2)}"
        text = text[match.end():]
    return text, where


@contextlib.contextmanager
def pxr_diagnostics(diag: Diagnostics, context: str = ""):
    """Trap Tf diagnostics: warnings -> `diag` warnings, Tf errors -> one-line FormatError."""
    from pxr import Tf

    seen: set[str] = set()
    try:
        with Tf.DiagnosticTrap() as trap:
            try:
                yield
            finally:
                for w in trap.GetWarnings():
                    try:
                        commentary = str(w.commentary)
                    except UnicodeDecodeError:  # pxr quotes corrupt names byte for byte
                        commentary = "a warning whose text is not UTF-8 (corrupt names in the file?)"
                    text = " ".join(commentary.split())
                    text = re.sub(r" \(instantiating stage on stage @[^)]*\)", "", text)
                    text = re.sub(r" <0x[0-9a-f]+>", "", text)
                    if text in seen:
                        continue
                    seen.add(text)
                    if any(p in text for p in _BENIGN):
                        diag.info("HW-I-USD", f"usd: {text}", where=context or None)
                    else:
                        diag.warn("HW-W-USD", f"usd: {text}", where=context or None)
                trap.Clear()
    except Tf.ErrorException as exc:
        message, where = tf_message(exc)
        raise FormatError(f"USD: {message}", code="HW-E-USD", where=where) from None


def open_stage(path: Path, options, diag: Diagnostics):
    """The composed stage of `path` (all payloads loaded), after the external-layer check."""
    from pxr import Usd

    path = Path(path)
    if path.suffix.lower() == ".usdz":
        _check_usdz(path)
    if needs_probe(path):
        probe_in_child(path)
    with pxr_diagnostics(diag), _quiet_stderr(diag):
        stage = Usd.Stage.Open(str(path), Usd.Stage.LoadAll)
    if stage is None:
        raise FormatError("USD: the stage could not be opened", code="HW-E-USD")
    _check_layers(stage, path, options)
    return stage


CRATE_MAGIC = b"PXR-USDC"
PROBE_TIMEOUT = 120.0  # seconds for the child to open the stage
_CRATE_REFERENCE = re.compile(rb"@[^@\n]*\.usd[cz]?(\[[^@\n]*\])?@", re.IGNORECASE)
_PROBE = """
import sys
from pxr import Usd
Usd.Stage.Open(sys.argv[1], Usd.Stage.LoadAll)
"""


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
                return True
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


def probe_in_child(path: Path) -> None:
    """Open the stage in a child Python first; a child killed by a signal is a one-line error.

    The crate reader of usd-core segfaults on some corrupt files (fixtures/fuzz/usd/*segfault*);
    in-process, that kills hwtool with no message and no exit code the contract allows.  The
    child costs a Python start and a pxr import (about 0.3-0.5 s, 95 MB, on the CI machine).
    A child that fails normally (pxr raised) is left to the parent, which reports it properly.
    """
    import signal
    import subprocess
    import sys

    try:
        run = subprocess.run([sys.executable, "-c", _PROBE, str(path)], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=PROBE_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise FormatError(f"USD: opening the stage did not finish in {PROBE_TIMEOUT:g} s",
                          code="HW-E-USD-HANG") from None
    except OSError:  # no way to start a child: open in-process as before
        return
    if run.returncode < 0:
        try:
            name = signal.Signals(-run.returncode).name
        except ValueError:
            name = f"signal {-run.returncode}"
        raise FormatError(f"USD: usd-core crashed ({name}) reading the file; a corrupt crate file?",
                          code="HW-E-USD-CRASH")


@contextlib.contextmanager
def _quiet_stderr(diag: Diagnostics):
    """Catch what pxr's C++ prints straight to file descriptor 2 (e.g. the crate reader's
    `failed call to posix_madvise`) and report it as one warning instead."""
    import os
    import sys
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
            lines = [ln.strip() for ln in sink.read().decode("utf-8", "replace").splitlines()
                     if ln.strip()]
    if lines:
        more = f" (and {len(lines) - 1} more line(s))" if len(lines) > 1 else ""
        diag.warn("HW-W-USD", f"usd: {lines[0][:300]}{more}")


def _check_usdz(path: Path) -> None:
    """A .usdz must be a zip archive; pxr's own message for garbage is obscure."""
    import zipfile

    if not zipfile.is_zipfile(path):
        raise FormatError("USDZ: not a zip archive", code="HW-E-USD")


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
