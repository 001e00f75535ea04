"""The one exception hierarchy of hwtool and the process exit codes.

Every error a reader, writer or command can raise on bad input is an `HwError`
with a stable code (``HW-E-...``), an optional file and an optional location
(byte or bit offset, line:column, node path).  Anything else escaping is a bug
and is reported as an internal error (CONTRACT.md, "Hostile and broken input").
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """Process exit codes, one meaning each (CONTRACT.md, "Output and exit codes")."""

    OK = 0
    INPUT_REJECTED = 1  # malformed input, or validation errors
    USAGE = 2
    IO = 3  # missing file, permission, disk full
    UNSUPPORTED = 4
    INTERNAL = 5


class HwError(Exception):
    """Base of all hwtool errors: a message, a stable code and a location."""

    exit_code: ExitCode = ExitCode.INPUT_REJECTED
    default_code: str = "HW-E-INPUT"

    def __init__(self, message: str, *, code: str | None = None,
                 where: str | None = None, file: str | None = None):
        super().__init__(message)
        self.message = message
        self.code = code or self.default_code
        self.where = where
        self.file = file

    def with_file(self, file: str) -> "HwError":
        """Attach the file name if none is set yet; returns self for re-raising."""
        if self.file is None:
            self.file = str(file)
        return self

    def one_line(self) -> str:
        """`error: FILE: what went wrong [CODE] at WHERE` (CONTRACT.md)."""
        parts = ["error: "]
        if self.file:
            parts.append(f"{self.file}: ")
        parts.append(f"{self.message} [{self.code}]")
        if self.where:
            parts.append(f" at {self.where}")
        return "".join(parts).replace("\n", " ")

    def __str__(self) -> str:
        return self.one_line()[len("error: "):]


class FormatError(HwError):
    """Input bytes or text that do not follow the format (truncated, corrupt, ...)."""

    default_code = "HW-E-FORMAT"


class ValidationError(HwError):
    """A scene that breaks a rule of the HoloWeb spec."""

    default_code = "HW-E-INVALID"


class LimitError(HwError):
    """Input that exceeds a documented safety cap (nodes, depth, vertices, ...)."""

    default_code = "HW-E-LIMIT"


class UsageError(HwError):
    """Bad command-line use: unknown format, conflicting options."""

    exit_code = ExitCode.USAGE
    default_code = "HW-E-USAGE"


class HwIOError(HwError):
    """The operating system refused: missing file, permission, disk full."""

    exit_code = ExitCode.IO
    default_code = "HW-E-IO"


class UnsupportedError(HwError):
    """Valid input that uses a feature hwtool does not implement."""

    exit_code = ExitCode.UNSUPPORTED
    default_code = "HW-E-UNSUPPORTED"


class InternalError(HwError):
    """A bug in hwtool (an invariant broke)."""

    exit_code = ExitCode.INTERNAL
    default_code = "HW-E-INTERNAL"


def at_byte(offset: int) -> str:
    return f"byte {offset}"


def at_bit(offset: int) -> str:
    return f"bit {offset}"


def at_line(line: int, column: int) -> str:
    return f"{line}:{column}"


def at_node(path: str) -> str:
    return f"node {path}"
