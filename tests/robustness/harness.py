"""Run robustness cases in sandboxed worker processes, with a time bound per case.

A `Case` is one input: mutated bytes for one file of a fixture's folder (the
rest of the folder copied beside it, so a .gltf still finds its .bin and an
.obj its .mtl), or a special path (a directory named like an input).
`WorkerPool.run(cases)` materializes each case in the worker's own scratch
folder, sends its path to a `worker.py` process (address space capped, see
there) and waits at most `timeout` seconds for the answer; a worker that
overruns is killed and reported as a ``hang``, one that dies as a ``crash``.
Two workers by default: this machine has two cores shared by the whole team.
"""

from __future__ import annotations

import json
import os
import queue
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
FIXTURES = ROOT / "fixtures"

DEFAULT_TIMEOUT = float(os.environ.get("HWTOOL_FUZZ_TIMEOUT", "60"))
STARTUP_TIMEOUT = 180.0
FOLDER_COPY_LIMIT = 4 << 20     # copy a fixture's folder beside the case when it is this small


@dataclass
class Case:
    """One input to try: `data` written as `target` inside a copy of `fixture`'s folder."""

    id: str
    format: str
    data: bytes | None              # None: `special` says what to create instead
    name: str                       # file name of the input passed to read_scene
    fixture: Path | None = None     # the original main file (its folder is copied)
    target: str | None = None       # relative path (in the folder) of the file replaced by data
    special: str | None = None      # the input named `name` is a "directory", a "device"
    #                                 (a symlink to /dev/zero) or a "fifo" instead of a file
    result: dict = field(default_factory=dict)

    def describe(self) -> str:
        r = self.result
        what = r.get("outcome", "?")
        if what == "bug":
            what += f" {r.get('type')}: {r.get('message')} {r.get('frames')}"
        return f"{self.id}: {what}"


def _folder_of(fixture: Path) -> Path | None:
    """The fixture's folder when small enough to copy whole (sidecars, textures), else None."""
    folder = fixture.parent
    total = 0
    for p in folder.rglob("*"):
        if p.is_file():
            total += p.stat().st_size
            if total > FOLDER_COPY_LIMIT:
                return None
    return folder


class _Worker:
    """One worker process and its scratch folder."""

    def __init__(self, scratch: Path, index: int):
        self.scratch = scratch / f"w{index}"
        self.scratch.mkdir(parents=True, exist_ok=True)
        self.copies: dict[Path, Path] = {}
        self.proc: subprocess.Popen | None = None
        self.buffer = b""

    def start(self) -> None:
        env = dict(os.environ, PYTHONHASHSEED="0", NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
        self.proc = subprocess.Popen([sys.executable, str(HERE / "worker.py")], cwd=str(self.scratch),
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, env=env, start_new_session=True)
        self.buffer = b""
        ready = self._read_line(STARTUP_TIMEOUT)
        if ready is None or "ready" not in json.loads(ready):
            self.stop()
            raise RuntimeError("robustness worker did not start")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if self.proc is not None:
            self.proc.wait()
            for stream in (self.proc.stdin, self.proc.stdout):
                try:
                    stream.close()
                except (OSError, BrokenPipeError):
                    pass
        self.proc = None

    def _read_line(self, timeout: float) -> str | None:
        deadline = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while b"\n" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([fd], [], [], left)
            if ready:
                chunk = os.read(fd, 65536)
                if not chunk:
                    return None
                self.buffer += chunk
        line, _, self.buffer = self.buffer.partition(b"\n")
        return line.decode()

    def _materialize(self, case: Case) -> tuple[Path, callable]:
        """Write the case to disk; returns its path and a function undoing the change."""
        if case.special:
            path = self.scratch / "special" / case.name
            path.parent.mkdir(parents=True, exist_ok=True)
            if case.special == "directory":
                path.mkdir()
            elif case.special == "device":
                path.symlink_to("/dev/zero")
            else:
                os.mkfifo(path)
            return path, lambda: shutil.rmtree(self.scratch / "special")
        folder = _folder_of(case.fixture) if case.fixture else None
        if folder is None:
            path = self.scratch / "solo" / case.name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(case.data)
            return path, lambda: shutil.rmtree(path.parent)
        copy = self.copies.get(folder)
        if copy is None:
            copy = self.scratch / f"f{len(self.copies)}"
            shutil.copytree(folder, copy)
            self.copies[folder] = copy
        target = copy / case.target
        target.write_bytes(case.data)
        original = folder / case.target

        def undo():
            shutil.copyfile(original, target)
            for extra in set(p for p in copy.rglob("*")) - set(copy / p.relative_to(folder)
                                                                for p in folder.rglob("*")):
                shutil.rmtree(extra) if extra.is_dir() else extra.unlink()  # what a reader left
        return copy / case.name, undo

    def run(self, case: Case, timeout: float) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        path, undo = self._materialize(case)
        started = time.monotonic()
        try:
            self.proc.stdin.write((json.dumps({"id": case.id, "path": str(path)}) + "\n").encode())
            self.proc.stdin.flush()
            line = self._read_line(timeout)
            seconds = time.monotonic() - started
            if line is None:
                code = self.proc.poll()
                self.stop()
                if code is None:
                    return {"outcome": "hang", "seconds": seconds}
                return {"outcome": "crash", "returncode": code, "seconds": seconds}
            result = json.loads(line)
            result["seconds"] = seconds
            return result
        except BrokenPipeError:
            code = self.proc.poll()
            self.stop()
            return {"outcome": "crash", "returncode": code, "seconds": time.monotonic() - started}
        finally:
            undo()


class WorkerPool:
    """`workers` sandboxed processes sharing one queue of cases."""

    def __init__(self, scratch: Path, workers: int = 2, timeout: float = DEFAULT_TIMEOUT):
        self.workers = [_Worker(scratch, i) for i in range(workers)]
        self.timeout = timeout

    def run(self, cases: list[Case]) -> list[Case]:
        todo: queue.Queue = queue.Queue()
        for c in cases:
            todo.put(c)
        errors: list[BaseException] = []

        def serve(worker: _Worker):
            try:
                while True:
                    try:
                        case = todo.get_nowait()
                    except queue.Empty:
                        return
                    case.result = worker.run(case, self.timeout)
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller
                errors.append(exc)

        threads = [threading.Thread(target=serve, args=(w,), daemon=True) for w in self.workers]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if errors:
            raise errors[0]
        return cases

    def close(self) -> None:
        for w in self.workers:
            w.stop()


def findings(cases: list[Case]) -> list[Case]:
    """Cases that broke the contract: a non-HwError, a hang, a crash, nondeterminism, a bad error."""
    bad = []
    for c in cases:
        r = c.result
        outcome = r.get("outcome")
        if outcome in ("bug", "hang", "crash"):
            bad.append(c)
        elif outcome == "decoded" and "late_error" not in r and not r.get("deterministic"):
            bad.append(c)
        elif outcome == "rejected" and not _good_error(r):
            bad.append(c)
        elif any(not _good_error(e) for e in r.get("export_errors", {}).values()):
            bad.append(c)       # HWTOOL_FUZZ_EXPORT: a writer refused the decoded scene badly
    return bad


def _good_error(r: dict) -> bool:
    """A rejection the contract accepts: a stable code, exit 1/3/4, one line."""
    return (r["code"].startswith("HW-E-") and r["exit"] in (1, 3, 4)
            and "\n" not in r["line"] and r["line"].startswith("error: "))
