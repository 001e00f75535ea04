"""Reading an input file's bytes, with the contract's I/O errors (exit code 3).

Readers call this rather than `Path.read_bytes` so a missing, unreadable or
vanished file is always the same one-line `HwIOError` with a stable code.
"""

from __future__ import annotations

from pathlib import Path

from .errors import HwIOError


def read_input_bytes(path: str | Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise HwIOError("no such file", code="HW-E-IO-MISSING", file=str(path)) from None
    except PermissionError:
        raise HwIOError("permission denied", code="HW-E-IO-PERMISSION", file=str(path)) from None
    except OSError as exc:
        raise HwIOError(f"cannot read: {exc.strerror or exc}", code="HW-E-IO-READ",
                        file=str(path)) from None


def is_pipe_or_device(path: str | Path) -> bool:
    """Whether `path` (followed through symlinks) is a pipe, a device or a socket: what a file a
    reader is pointed at must not be, since reading a pipe nobody writes waits for ever and
    /dev/zero never ends.  A missing or unreadable path is not (its reader reports it)."""
    import stat

    try:
        mode = Path(path).stat().st_mode
    except (OSError, ValueError):   # ValueError: a NUL byte in the name
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))
