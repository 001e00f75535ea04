"""The sandboxed side of the robustness sweep: reads cases from stdin, one JSON per line.

Run by `harness.WorkerPool` as ``python worker.py``, never imported by tests.
The process caps its own address space (RLIMIT_AS) before importing hwtool, so
an input that makes a reader allocate without bound fails with MemoryError
here (a finding) instead of swapping the machine; the parent kills it when a
case overruns its time bound (a hang).  File descriptor 2 goes to a scratch
file so anything a reader or a C++ library prints behind hwtool's back is
reported with the case.

Per case ``{"id", "path"}`` the worker answers ``{"id", "outcome", ...}``:

- ``rejected``: `read_scene` raised an HwError (code, exit code, where, one line);
- ``decoded``: it returned a Scene, whose geometry was then decoded (as
  ``inspect --check`` does), written to .hwb, re-read and re-written, and read
  from the file a second time: ``deterministic`` says all three .hwb byte strings
  agree.  A HwError in those later steps is ``late_error`` (rejected, but late).
  With ``HWTOOL_FUZZ_EXPORT=.glb,.obj,...`` the scene is also written in those
  formats; a HwError there is recorded in ``export_errors``;
- ``bug``: anything else escaped (type, message, the innermost frames).
"""

from __future__ import annotations

import json
import logging
import os
import resource
import sys
import tempfile
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# also write every decoded case in these formats (e.g. ".glb,.obj,.usda"): the output side
EXPORTS = [e for e in os.environ.get("HWTOOL_FUZZ_EXPORT", "").split(",") if e]


def _limit_memory() -> None:
    limit = int(os.environ.get("HWTOOL_FUZZ_MEMORY", str(3 << 30)))
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _capture_stderr():
    """Point fd 2 at a scratch file; returns a function giving what was written since last call."""
    fd, name = tempfile.mkstemp(prefix="hwfuzz-stderr-")
    os.close(fd)
    append = os.open(name, os.O_WRONLY | os.O_APPEND)
    reader = open(name, "rb")
    os.unlink(name)
    os.dup2(append, 2)
    os.close(append)
    sys.stderr = open(2, "w", buffering=1, closefd=False)

    def drain() -> str:
        sys.stderr.flush()
        return reader.read().decode("utf-8", "replace")

    return drain


def _bug(exc: BaseException) -> dict:
    frames = traceback.extract_tb(exc.__traceback__)
    where = [f"{Path(f.filename).name}:{f.lineno} {f.name}" for f in frames[-4:]]
    return {"outcome": "bug", "type": type(exc).__name__, "message": str(exc)[:300], "frames": where}


def _hwerror(exc) -> dict:
    return {"code": exc.code, "exit": int(exc.exit_code), "where": exc.where, "line": exc.one_line(),
            "type": type(exc).__name__}


def run_case(path: Path) -> dict:
    from hwtool.api import read_scene
    from hwtool.binary.reader import from_bytes
    from hwtool.binary.writer import to_bytes
    from hwtool.cli.inspect import geometry_stats
    from hwtool.errors import HwError

    try:
        scene = read_scene(path)
    except HwError as exc:
        return {"outcome": "rejected", **_hwerror(exc)}
    except BaseException as exc:  # noqa: BLE001 - the finding itself
        return _bug(exc)
    result = {"outcome": "decoded"}
    try:
        geometry_stats(scene)                # decode every Geom's stream, as inspect --check does
        first = to_bytes(scene)
        second = to_bytes(from_bytes(first))
        third = to_bytes(read_scene(path))
        result["deterministic"] = first == second == third
        result["hwb_bytes"] = len(first)
    except HwError as exc:
        result["late_error"] = _hwerror(exc)
    except BaseException as exc:  # noqa: BLE001
        return {**_bug(exc), "stage": "after read_scene"}
    for extension in EXPORTS:
        try:
            _export(scene, extension)
        except HwError as exc:
            result.setdefault("export_errors", {})[extension] = _hwerror(exc)
        except BaseException as exc:  # noqa: BLE001
            return {**_bug(exc), "stage": f"export to {extension}"}
    return result


def _export(scene, extension: str) -> None:
    """Write the decoded scene in another format (HWTOOL_FUZZ_EXPORT), then remove what was written."""
    import shutil

    from hwtool.api import write_scene
    from hwtool.diagnostics import Diagnostics

    folder = Path(tempfile.mkdtemp(prefix="hwfuzz-export-"))
    try:
        write_scene(scene, folder / f"out{extension}", diag=Diagnostics(echo=False))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _warm_up() -> None:
    """Encode and decode a tiny mesh, so numba compiles (or loads) its kernels before any timed case."""
    import numpy as np

    from hwtool.compress.decoder import decode
    from hwtool.compress.geom import make_geom

    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1]], dtype=np.float64)
    triangles = np.array([[0, 1, 2], [1, 3, 2]], dtype=np.int32)
    decode(make_geom(positions, triangles).geometry)


def main() -> None:
    _limit_memory()
    sys.path.insert(0, str(ROOT))
    drain = _capture_stderr()
    out = sys.stdout
    sys.stdout = sys.stderr                  # nothing a reader prints may corrupt the protocol
    import hwtool.api  # noqa: F401 - warm imports before the first timed case
    hwlog = logging.getLogger("hwtool")      # diagnostics are logged; only other output is stray
    hwlog.addHandler(logging.NullHandler())
    hwlog.propagate = False
    _warm_up()
    print(json.dumps({"ready": os.getpid()}), file=out, flush=True)
    drain()
    for line in sys.stdin:
        case = json.loads(line)
        result = run_case(Path(case["path"]))
        result["id"] = case["id"]
        result["stderr"] = drain()[-500:]
        print(json.dumps(result), file=out, flush=True)


if __name__ == "__main__":
    main()
